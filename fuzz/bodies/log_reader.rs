//! The body of the `log_reader` fuzz target: any bytes read as a log never
//! panic, and what is read is consistent.

/// Read `data` as an event log; panics only on a broken reader invariant.
pub fn log_reader(data: &[u8]) {
    let Ok(c) = rupture::kernel::log::read_log_bytes(data, "fuzz") else {
        return;
    };
    assert!(c.bytes == data.len() as u64);
    assert!(c.disorder.len() as u64 == c.header.element_count);
    for (k, t) in c.ticks.iter().enumerate() {
        assert!(t.tick == k as u64 + 1, "ticks are consecutive from 1");
        assert!(t.events.iter().all(|e| e.tick == t.tick));
    }
    let last = c.ticks.last().map_or(0, |t| t.tick);
    assert!(c.checkpoints.windows(2).all(|w| w[0].tick() < w[1].tick()));
    assert!(
        c.checkpoints
            .iter()
            .all(|cp| cp.tick() >= 1 && cp.tick() <= last)
    );
    if let Some(d) = &c.damage {
        assert!(d.offset <= c.bytes);
    }
}
