//! Fuzz suite (issue 20, item 14): every built-in scenario mutated key by key,
//! and damaged event logs. Bad input must give a clear error (exit 2, or 1
//! for a damaged log) naming the file or scenario and the key, line or byte
//! offset; never a panic, an abort or a silent success.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use rupture::resources::{self, Allowances, MemoryLimit};
use rupture::scenario::{BUILTINS, Scenario};

#[path = "common/binary.rs"]
mod binary;
use binary::{Scratch, rupture, text};

/// Every key path of a TOML table (tables and arrays recursed into).
fn paths(v: &toml::Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                prefix.push(k.clone());
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(format!("[{i}]"));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// The value at `path`'s parent and the last key, mutated by `f`.
fn mutate(root: &mut toml::Value, path: &[String], f: &dyn Fn(&mut toml::Value, &str)) {
    let (last, parents) = path.split_last().unwrap();
    let mut cur = root;
    for k in parents {
        cur = match k.strip_prefix('[') {
            Some(i) => {
                &mut cur.as_array_mut().unwrap()[i.trim_end_matches(']').parse::<usize>().unwrap()]
            }
            None => cur.as_table_mut().unwrap().get_mut(k).unwrap(),
        };
    }
    f(cur, last);
}

/// The replacement values: wrong types, signs, non-finite, huge, deep, long.
fn replacements() -> Vec<(&'static str, toml::Value)> {
    use toml::Value as V;
    let mut deep = V::Integer(1);
    for _ in 0..60 {
        deep = V::Array(vec![deep]);
    }
    vec![
        ("string", V::String("x".into())),
        ("bool", V::Boolean(true)),
        ("-1", V::Integer(-1)),
        ("0", V::Integer(0)),
        ("i64::MAX", V::Integer(i64::MAX)),
        ("NaN", V::Float(f64::NAN)),
        ("inf", V::Float(f64::INFINITY)),
        ("-inf", V::Float(f64::NEG_INFINITY)),
        ("-0.0", V::Float(-0.0)),
        ("1e300", V::Float(1e300)),
        ("1e-300", V::Float(1e-300)),
        ("-1e300", V::Float(-1e300)),
        ("long string", V::String("7".repeat(100_000))),
        (
            "long unit",
            V::String(format!("1 {}m{}", "(".repeat(3_000), ")".repeat(3_000))),
        ),
        ("bad unit", V::String("1 kg^99999999999".into())),
        ("deep array", deep),
        ("empty table", V::Table(toml::Table::new())),
        ("array", V::Array(vec![V::Integer(1), V::Float(2.5)])),
    ]
}

/// Each message of a rejected mutation names the scenario and the key or a line.
fn check_message(origin: &str, path: &[String], what: &str, m: &str) {
    assert!(
        m.starts_with(origin),
        "{origin} {path:?} ({what}): origin missing: {m}"
    );
    assert!(
        m.len() < 4000,
        "{origin} {path:?} ({what}): {} bytes",
        m.len()
    );
    let keys: Vec<&str> = path
        .iter()
        .filter(|k| !k.starts_with('['))
        .map(String::as_str)
        .collect();
    let named = m.contains("line ")
        || keys.iter().any(|k| m.contains(k))
        || m.contains("scenario needs")
        || m.contains("section");
    assert!(
        named,
        "{origin} {path:?} ({what}): names neither a key nor a line: {m}"
    );
}

#[test]
fn mutated_builtins_are_refused_clearly_or_accepted_never_a_panic() {
    let four = MemoryLimit {
        bytes: 4.0 * 1024f64.powi(3),
        source: "fuzz".into(),
    };
    let reps = replacements();
    let (mut cases, mut refused) = (0usize, 0usize);
    for (name, src) in BUILTINS {
        let root: toml::Value = toml::from_str(src).unwrap();
        let mut all = Vec::new();
        paths(&root, &mut Vec::new(), &mut all);
        let origin = format!("built-in {name}");
        for path in &all {
            let mut variants: Vec<(String, toml::Value)> = Vec::new();
            let mut deleted = root.clone();
            mutate(&mut deleted, path, &|parent, last| match parent {
                toml::Value::Table(t) => {
                    t.remove(last);
                }
                toml::Value::Array(a) => {
                    a.remove(last[1..last.len() - 1].parse::<usize>().unwrap());
                }
                _ => {}
            });
            variants.push(("deleted".into(), deleted));
            for (what, v) in &reps {
                let mut m = root.clone();
                mutate(&mut m, path, &|parent, last| match parent {
                    toml::Value::Table(t) => {
                        t.insert(last.to_string(), v.clone());
                    }
                    toml::Value::Array(a) => {
                        a[last[1..last.len() - 1].parse::<usize>().unwrap()] = v.clone();
                    }
                    _ => {}
                });
                variants.push(((*what).into(), m));
            }
            for (what, v) in variants {
                let Ok(text) = toml::to_string(&v) else {
                    continue;
                };
                cases += 1;
                let r = catch_unwind(AssertUnwindSafe(|| {
                    let s = Scenario::from_toml(&text, &origin)?;
                    let plan = s.resource_plan();
                    let checked =
                        resources::check(&origin, &plan, 1, Some(&four), Allowances::default());
                    Ok::<_, rupture::scenario::ScenarioError>((
                        s,
                        checked.map_err(|e| e.to_string()),
                    ))
                }));
                match r {
                    Err(_) => panic!("{name} {path:?} ({what}): panicked"),
                    Ok(Err(e)) => {
                        refused += 1;
                        check_message(&origin, path, &what, &e.to_string());
                    }
                    Ok(Ok((s, Err(e)))) => {
                        refused += 1;
                        assert!(e.contains("--allow-"), "{name} {path:?} ({what}): {e}");
                        let _ = s;
                    }
                    Ok(Ok((s, Ok(())))) => {
                        // Accepted: it must read back from its resolved form.
                        let again = Scenario::from_toml(&s.resolved_toml(), "resolved")
                            .unwrap_or_else(|e| panic!("{name} {path:?} ({what}): resolved TOML does not read back: {e}"));
                        assert_eq!(
                            again.resolved_toml(),
                            s.resolved_toml(),
                            "{name} {path:?} ({what})"
                        );
                    }
                }
            }
        }
    }
    assert!(cases > 3000, "{cases} cases");
    assert!(refused > cases / 3, "{refused} of {cases} refused");
}

fn tmp(tag: &str) -> Scratch {
    Scratch::new("fuzz", tag)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A few hundred mutations through `rupture validate`: exit 0 or 2, never a signal, and the message names the file.
#[test]
fn validate_exits_0_or_2_with_the_file_named() {
    let dir = tmp("validate");
    let reps = replacements();
    let mut cases = 0;
    for name in [
        "fbm_local",
        "lattice_flux_smoke",
        "beam_fig19_mid",
        "kgd_cohesive_smoke",
    ] {
        let src = BUILTINS.iter().find(|(n, _)| *n == name).unwrap().1;
        let root: toml::Value = toml::from_str(src).unwrap();
        let mut all = Vec::new();
        paths(&root, &mut Vec::new(), &mut all);
        for (k, path) in all.iter().enumerate().filter(|(k, _)| k % 2 == 0) {
            for (j, (what, v)) in reps.iter().enumerate().filter(|(j, _)| (j + k) % 3 == 0) {
                let mut m = root.clone();
                mutate(&mut m, path, &|parent, last| {
                    if let toml::Value::Table(t) = parent {
                        t.insert(last.to_string(), v.clone());
                    }
                });
                let file = dir.join(format!("{name}-{k}-{j}.toml"));
                std::fs::write(&file, toml::to_string(&m).unwrap()).unwrap();
                let o = rupture(&["validate", s(&file)]);
                cases += 1;
                let msg = text(&o);
                match o.status.code() {
                    Some(0) => {}
                    // The file, or for a resource refusal the scenario it holds.
                    Some(2) => assert!(
                        (msg.contains(s(&file)) || msg.contains(&format!("scenario {name}:")))
                            && msg.len() < 4000,
                        "{path:?} ({what}): {}",
                        &msg[..msg.len().min(4000)]
                    ),
                    c => panic!("{name} {path:?} ({what}): status {c:?}: {msg}"),
                }
            }
        }
    }
    // Text-level damage the TOML writer cannot produce: deep nesting, unclosed tables.
    let src = BUILTINS.iter().find(|(n, _)| *n == "fbm_local").unwrap().1;
    let deep = format!("fibers = {}1{}", "[".repeat(30_000), "]".repeat(30_000));
    let damaged = [
        src.replacen("fibers = ", &format!("{deep}\nx = "), 1),
        src.replacen("[drive]", "[drive", 1),
        src.replacen("=", "", 1),
        format!("{src}\n[[[["),
        src.replacen("seed = 1", &format!("seed = \"{}\"", "9".repeat(40)), 1),
        src.replacen("seed = 1", "seed = -5", 1),
    ];
    for (k, t) in damaged.iter().enumerate() {
        let file = dir.join(format!("damaged-{k}.toml"));
        std::fs::write(&file, t).unwrap();
        let o = rupture(&["validate", s(&file)]);
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(2), "damaged {k}: {msg}");
        assert!(
            msg.contains(s(&file)) && msg.len() < 4000,
            "damaged {k}: {msg}"
        );
        cases += 1;
    }
    assert!(cases > 200, "{cases} cases");
}

/// Damaged logs: truncated at many offsets, bit-flipped, with garbage appended.
#[test]
fn damaged_logs_are_reported_with_the_file_and_byte_offset_never_a_panic() {
    let dir = tmp("logs");
    let run = dir.join("run");
    let o = rupture(&[
        "run",
        "fbm_local",
        "--set",
        "fiber_bundle.fibers=300",
        "--out",
        s(&run),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let log = std::fs::read(run.join("events.rlog")).unwrap();
    let n = log.len();
    let mut damaged: Vec<(String, Vec<u8>)> = Vec::new();
    for cut in (0..64).chain((64..n).step_by(n / 40 + 1)) {
        damaged.push((format!("truncated at {cut}"), log[..cut].to_vec()));
    }
    for k in 0..40 {
        let at = (k * 7919 + 13) % n;
        let mut l = log.clone();
        l[at] ^= 1 << (k % 8);
        damaged.push((format!("bit {} of byte {at} flipped", k % 8), l));
    }
    for (what, tail) in [
        ("garbage", b"garbage!".to_vec()),
        (
            "a huge frame length",
            vec![0xff, 0xff, 0xff, 0x7f, 0, 0, 0, 0],
        ),
    ] {
        let mut l = log.clone();
        l.extend_from_slice(&tail);
        damaged.push((format!("{what} appended"), l));
    }
    for (k, (what, bytes)) in damaged.iter().enumerate() {
        let file = dir.join(format!("d{k}.rlog"));
        std::fs::write(&file, bytes).unwrap();
        for args in [
            vec!["replay", s(&file)],
            vec!["replay", s(&file), "--verify"],
            vec!["stats", s(&file), "--bootstrap", "0"],
        ] {
            let o = rupture(&args);
            let msg = text(&o);
            let code = o.status.code();
            assert!(code.is_some(), "{what}: {args:?} killed by a signal: {msg}");
            assert!(!msg.contains("panicked"), "{what}: {args:?}: {msg}");
            let reported = msg.contains("byte offset") || msg.contains(s(&file));
            match code {
                // A damaged log is reported and never passes as whole: exit 1
                // (its readable part used, with the warning) or 2 (unreadable).
                Some(1 | 2) => assert!(reported, "{what}: {args:?}: {msg}"),
                c => panic!("{what}: {args:?}: status {c:?}: {msg}"),
            }
        }
    }
}

#[path = "../fuzz/bodies/log_reader.rs"]
mod log_reader_body;
#[path = "../fuzz/bodies/scenario_parser.rs"]
mod scenario_parser_body;

/// The bodies of the cargo-fuzz targets (`fuzz/`, which needs nightly) on a
/// small corpus: every built-in scenario and a few damaged variants of each,
/// and a log with checkpoint frames cut at every 97th offset and with bytes
/// flipped, and arbitrary byte strings.
#[test]
fn fuzz_bodies_on_a_corpus() {
    for (name, text) in BUILTINS {
        scenario_parser_body::scenario_parser(text.as_bytes());
        let bytes = text.as_bytes();
        for cut in (0..bytes.len()).step_by(53) {
            scenario_parser_body::scenario_parser(&bytes[..cut]);
        }
        let doubled = format!("{text}\n{text}");
        scenario_parser_body::scenario_parser(doubled.as_bytes());
        let _ = name;
    }
    let dir = tmp("fuzz-bodies");
    let out = dir.join("run");
    let o = rupture(&[
        "run",
        "fbm_local",
        "--out",
        s(&out),
        "--quiet",
        "--set",
        "fiber_bundle.fibers=500",
        "--set",
        "output.checkpoint_every=20",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let log = std::fs::read(out.join("events.rlog")).unwrap();
    assert!(
        !rupture::kernel::log::read_log_bytes(&log, "corpus")
            .unwrap()
            .checkpoints
            .is_empty()
    );
    log_reader_body::log_reader(&log);
    for cut in (0..log.len()).step_by(97) {
        log_reader_body::log_reader(&log[..cut]);
    }
    for i in (0..log.len()).step_by(89) {
        let mut b = log.clone();
        b[i] ^= 0xa5;
        log_reader_body::log_reader(&b);
    }
    let mut lcg = 0x9e37_79b9_7f4a_7c15u64;
    for n in 0..200 {
        let bytes: Vec<u8> = (0..n * 3)
            .map(|_| {
                lcg = lcg
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (lcg >> 56) as u8
            })
            .collect();
        log_reader_body::log_reader(&bytes);
        let mut prefixed = rupture::kernel::log::MAGIC.to_vec();
        prefixed.extend_from_slice(&1u32.to_le_bytes());
        prefixed.extend_from_slice(&bytes);
        log_reader_body::log_reader(&prefixed);
        scenario_parser_body::scenario_parser(&bytes);
    }
}
