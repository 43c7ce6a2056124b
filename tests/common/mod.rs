//! Helpers shared by the integration tests.

/// Compare `lines` with the reviewed YAML snapshot `name` in the top-level `snapshots/`.
#[allow(dead_code)]
pub fn assert_snapshot(name: &str, lines: &[String]) {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(concat!(env!("CARGO_MANIFEST_DIR"), "/snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| insta::assert_yaml_snapshot!(name, lines));
}

/// The built-in scenario `name` with `key=value` overrides (a test bug panics).
#[allow(dead_code)]
pub fn builtin_with(name: &str, sets: &[&str]) -> rupture::scenario::Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let text = rupture::scenario::builtin(name).unwrap_or_else(|| panic!("no built-in {name}"));
    rupture::scenario::Scenario::from_toml_with(text, name, &sets).unwrap()
}

/// Run a scenario in memory and return its tick records and how the run ended.
#[allow(dead_code)]
pub fn run_in_memory(
    s: rupture::scenario::Scenario,
) -> (Vec<rupture::kernel::TickRecord>, rupture::kernel::RunEnd) {
    let mut sim = rupture::simulation::Simulation::new(s).unwrap();
    let mut ticks = Vec::new();
    let end = sim.run(&mut ticks).unwrap();
    (ticks, end)
}

/// Run `s` into the fresh directory `<temp>/rupture-<tag>-<pid>` and read its
/// log back; the caller removes the directory.
#[allow(dead_code)]
pub fn run_logged(
    s: rupture::scenario::Scenario,
    tag: &str,
) -> (
    rupture::run::Summary,
    rupture::kernel::log::LogContents,
    std::path::PathBuf,
) {
    let dir = std::env::temp_dir().join(format!("rupture-{tag}-{}", std::process::id()));
    let o = rupture::run::RunOptions {
        out: Some(dir.clone()),
        force: true,
        progress: false,
        ..Default::default()
    };
    let summary = rupture::run::run_to_dir(s, &o).unwrap();
    let log = rupture::kernel::log::read_log(&dir.join("events.rlog")).unwrap();
    (summary, log, dir)
}

/// The log replays to its final digest and `verify` re-runs it identically.
#[allow(dead_code)]
pub fn assert_replays(log: &rupture::kernel::log::LogContents) {
    use rupture::replay;
    assert_eq!(
        replay::replay(log, Default::default())
            .unwrap()
            .digest_matches(),
        Some(true),
        "the replay reaches the logged final digest"
    );
    assert_eq!(
        replay::verify(log, Default::default()).unwrap().verdict,
        replay::Verdict::Identical,
        "verify re-runs the log identically"
    );
}
