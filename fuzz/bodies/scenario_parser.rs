//! The body of the `scenario_parser` fuzz target: any text parsed as a
//! scenario never panics, and an accepted scenario's resolved form is
//! accepted again and resolves to itself.

/// Parse `data` as a scenario file; panics only on a broken parser invariant.
pub fn scenario_parser(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(s) = rupture::scenario::Scenario::from_toml(text, "fuzz") else {
        return;
    };
    let resolved = s.resolved_toml();
    let again = rupture::scenario::Scenario::from_toml(&resolved, "fuzz (resolved)")
        .expect("a resolved scenario is accepted");
    assert!(again.resolved_toml() == resolved, "resolving is idempotent");
}
