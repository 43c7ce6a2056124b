//! The global logging flags: `--log LEVEL` on stderr, `--log-json FILE`.
//!
//! Every line is stamped with the simulation time instead of the wall
//! clock: `t=…` padded on the terminal, the bare number as the JSON
//! `timestamp`. The time is carried by the spans: the scheduler opens one
//! `avalanche` span per drive tick with a `time` field; [`SimulationTimeLayer`]
//! keeps it in that span's extensions and in those of every span enclosing it
//! (so a line after a tick, e.g. from a tick sink, carries the time of the last
//! tick entered in its run). A line outside every such span carries 0.

use std::fmt;
use std::io::IsTerminal;
use std::path::Path;

use tracing::field::{Field, Visit};
use tracing::span::{Attributes, Id};
use tracing::{Event, Subscriber};
use tracing_subscriber::Layer;
use tracing_subscriber::fmt::format::{FmtSpan, JsonFields, Writer};
use tracing_subscriber::fmt::time::FormatTime;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;

use super::{Failure, Touched, bad_input};

/// Start logging: stderr at `level` (or `RUST_LOG`, or `warn`, or
/// `rupture=trace` when `trace`), and a JSON copy in `json` if given.
pub fn init(level: Option<&str>, json: Option<&Path>, trace: bool) -> Result<(), Failure> {
    let spec = match level {
        Some(l) => l.to_string(),
        None => std::env::var("RUST_LOG")
            .unwrap_or_else(|_| if trace { "rupture=trace" } else { "warn" }.to_string()),
    };
    let filter = || {
        tracing_subscriber::EnvFilter::try_new(&spec).map_err(|e| {
            bad_input(format!(
                "--log {spec:?} is not a valid level or filter ({e}); use error, warn, info, debug or trace"
            ))
        })
    };
    // The same filter as the formatters: a span no formatter shows costs nothing.
    let times = SimulationTimeLayer.with_filter(filter()?);
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_span_events(FmtSpan::CLOSE)
        .event_format(Stamped { json: false })
        .with_filter(filter()?);
    let json_layer = match json {
        None => None,
        Some(path) => {
            let file = std::fs::File::create(path).map_err(|e| {
                bad_input(format!(
                    "{}: cannot create the JSON log: {e}",
                    path.display()
                ))
            })?;
            Some(
                tracing_subscriber::fmt::layer()
                    .with_span_events(FmtSpan::CLOSE)
                    .with_ansi(false)
                    .fmt_fields(JsonFields::new())
                    .event_format(Stamped { json: true })
                    .with_writer(std::sync::Mutex::new(file))
                    .with_filter(filter()?),
            )
        }
    };
    tracing_subscriber::registry()
        .with(times)
        .with(stderr)
        .with(json_layer)
        .try_init()
        .map_err(|e| Failure(1, format!("cannot start logging: {e}")))
}

/// The simulation time of a span: its own `time` field, or the time of the
/// last tick entered inside it.
#[derive(Debug, Clone, Copy)]
struct SimulationTime(f64);

/// Records the `time` field of new spans and, when such a span is entered,
/// hands its time to every span enclosing it.
struct SimulationTimeLayer;

/// Finds the `time` field among a span's fields.
struct TimeField(Option<f64>);

impl Visit for TimeField {
    fn record_f64(&mut self, field: &Field, value: f64) {
        if field.name() == "time" {
            self.0 = Some(value);
        }
    }

    fn record_debug(&mut self, _field: &Field, _value: &dyn fmt::Debug) {}
}

impl<S> Layer<S> for SimulationTimeLayer
where
    S: Subscriber + for<'a> LookupSpan<'a>,
{
    fn on_new_span(&self, attrs: &Attributes<'_>, id: &Id, ctx: Context<'_, S>) {
        let mut time = TimeField(None);
        attrs.record(&mut time);
        if let (Some(t), Some(span)) = (time.0, ctx.span(id)) {
            span.extensions_mut().replace(SimulationTime(t));
        }
    }

    fn on_enter(&self, id: &Id, ctx: Context<'_, S>) {
        let Some(span) = ctx.span(id) else {
            return;
        };
        let Some(t) = span.extensions().get::<SimulationTime>().copied() else {
            return;
        };
        for outer in span.scope().skip(1) {
            outer.extensions_mut().replace(t);
        }
    }
}

/// The formatters of tracing-subscriber (full text, or JSON with the span
/// list and the current span), stamped with the simulation time of the line.
struct Stamped {
    json: bool,
}

impl<S, N> FormatEvent<S, N> for Stamped
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'w> FormatFields<'w> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        writer: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        let t = ctx
            .event_scope()
            .into_iter()
            .flatten()
            .find_map(|span| span.extensions().get::<SimulationTime>().map(|t| t.0))
            .unwrap_or(0.0);
        let clock = Clock { t, json: self.json };
        let format = tracing_subscriber::fmt::format().with_timer(clock);
        if self.json {
            format
                .json()
                .with_span_list(true)
                .with_current_span(true)
                .format_event(ctx, writer, event)
        } else {
            format.format_event(ctx, writer, event)
        }
    }
}

/// The time stamp of one line.
struct Clock {
    t: f64,
    json: bool,
}

impl FormatTime for Clock {
    fn format_time(&self, w: &mut Writer<'_>) -> fmt::Result {
        let t = self.t;
        if self.json {
            write!(w, "{t}")
        } else {
            write!(w, "t={t:<10}")
        }
    }
}

/// `--log-json FILE`: refuse an existing FILE unless the command replaces
/// files (`run --force`), and any FILE the command reads or that lies in a
/// directory it reads or writes (it would be overwritten, or deleted with the run).
pub fn check_json_path(path: Option<&Path>, touched: &Touched) -> Result<(), Failure> {
    let Some(path) = path else {
        return Ok(());
    };
    let target = rupture::output::fs::resolved(path);
    for f in &touched.files {
        if rupture::output::fs::resolved(f) == target {
            return Err(bad_input(format!(
                "--log-json {}: is also an input or output of this command; choose another file",
                path.display()
            )));
        }
    }
    for d in &touched.dirs {
        let d = rupture::output::fs::resolved(d);
        if d.is_dir() && target.starts_with(&d) || d == target {
            return Err(bad_input(format!(
                "--log-json {}: lies in {}, which this command reads or writes; choose a file outside it",
                path.display(),
                d.display()
            )));
        }
    }
    if path.exists() && !touched.replaces {
        return Err(bad_input(format!(
            "--log-json {}: exists; rupture does not overwrite it (remove it, choose another file, or pass --force to `run`)",
            path.display()
        )));
    }
    Ok(())
}
