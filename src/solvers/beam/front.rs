//! The debonding front's speed on a fixed time grid: the measure of the
//! paper's Fig. 19 statement that the front "alternates periods of fast
//! growth with periods of slow down".
//!
//! A bond is one element, so the front x_i(t) is a staircase of element
//! lengths h whose steps fall on time steps Δt: the speed per release
//! interval, h/(t_k − t_{k−1}), takes only the values h/(nΔt) and is no
//! measure of the physics. Here the front is X(t), the piecewise-linear
//! curve through the release points (t_k, x_k), and its speed is the mean
//! over a window w centred on each grid time,
//!
//! (F1) v(t) = [X(t + w/2) − X(t − w/2)] / w,
//!
//! on the grid t = t₀ + j·w/2 from the first release. The run's figures
//! take w = T_f/12 with T_f = 2π (ρA/k)^{1/2} the period of the foundation
//! (B1 without bending): a time scale of the physics, not of the mesh, short
//! enough to resolve oscillations of the bonded part and several release
//! intervals long (0.52 ms in the built-ins: 7 intervals at 400 elements
//! and 35 m/s). A turn of the speed is a grid point that is
//! the largest (or smallest) value within ±`reach` and exceeds (or stays
//! below) both ends of that neighbourhood by at least `prominence`: a
//! maximum is a period of fast growth, a minimum a slow-down.

/// The window of (F1) for a beam: T_f/12, T_f = 2π (ρA/k)^{1/2}.
pub fn window_for(rho_a: f64, foundation_stiffness: f64) -> f64 {
    2.0 * std::f64::consts::PI * (rho_a / foundation_stiffness).sqrt() / 12.0
}

/// The release points (t_k, x_k) of a front sampled once per tick: every
/// sample where the front moved (the initial front is not one: before the
/// first release the front stands still, and no speed is measured).
pub fn release_points(front: impl IntoIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut front = front.into_iter();
    let Some((_, mut at)) = front.next() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (t, x) in front {
        if x != at {
            out.push((t, x));
            at = x;
        }
    }
    out
}

/// The front speed (F1): `(t, v)` on the half-window grid from the first to
/// the last release point that a whole window fits in. `releases` are the
/// points `(t_k, x_k)` in time order; fewer than two give no speed.
pub fn front_speed(releases: &[(f64, f64)], window: f64) -> Vec<(f64, f64)> {
    let (Some(first), Some(last)) = (releases.first(), releases.last()) else {
        return Vec::new();
    };
    if releases.len() < 2 || window.is_nan() || window <= 0.0 {
        return Vec::new();
    }
    let half = 0.5 * window;
    let mut out = Vec::new();
    let mut j = 1u64;
    loop {
        let t = first.0 + j as f64 * half;
        if t + half > last.0 {
            break;
        }
        out.push((
            t,
            (front_at(releases, t + half) - front_at(releases, t - half)) / window,
        ));
        j += 1;
    }
    out
}

/// X(t): the front interpolated linearly between the release points
/// (constant beyond them).
fn front_at(releases: &[(f64, f64)], t: f64) -> f64 {
    let k = releases.partition_point(|p| p.0 <= t);
    match (k.checked_sub(1).map(|i| releases[i]), releases.get(k)) {
        (Some((t0, x0)), Some(&(t1, x1))) if t1 > t0 => x0 + (x1 - x0) * (t - t0) / (t1 - t0),
        (Some((_, x0)), _) => x0,
        (None, Some(&(_, x1))) => x1,
        (None, None) => 0.0,
    }
}

/// Whether a turn of the front speed is fast growth or a slow-down.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurnKind {
    /// A local maximum of the speed.
    Fast,
    /// A local minimum of the speed.
    Slow,
}

/// A turn of the front speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    /// Maximum or minimum.
    pub kind: TurnKind,
    /// Its time (s).
    pub time: f64,
    /// The speed there (m/s).
    pub speed: f64,
}

/// The turns of `speed` (from [`front_speed`]): grid points that are the
/// extreme value within ±`reach` points and differ from both ends of that
/// neighbourhood by at least `prominence` (m/s). Of equal neighbouring
/// extremes only the first counts.
pub fn speed_turns(speed: &[(f64, f64)], reach: usize, prominence: f64) -> Vec<Turn> {
    let mut turns: Vec<Turn> = Vec::new();
    if reach == 0 || speed.len() < 2 * reach + 1 {
        return turns;
    }
    for i in reach..speed.len() - reach {
        let around = &speed[i - reach..=i + reach];
        let v = speed[i].1;
        let (ends_lo, ends_hi) = {
            let (a, b) = (speed[i - reach].1, speed[i + reach].1);
            (a.min(b), a.max(b))
        };
        let kind = if around.iter().all(|p| p.1 <= v) && v - ends_hi >= prominence {
            TurnKind::Fast
        } else if around.iter().all(|p| p.1 >= v) && ends_lo - v >= prominence {
            TurnKind::Slow
        } else {
            continue;
        };
        let repeated = turns
            .last()
            .is_some_and(|t| t.kind == kind && speed[i - 1].1 == v);
        if !repeated {
            turns.push(Turn {
                kind,
                time: speed[i].0,
                speed: v,
            });
        }
    }
    turns
}

/// The turns a run reports (`front_speed.csv`, its figure and the Fig. 19
/// test): extreme within ±6 grid points (±T_f/4 with the window T_f/12),
/// and 2 % of the largest speed above (below) both ends of that
/// neighbourhood.
pub fn run_turns(speed: &[(f64, f64)]) -> Vec<Turn> {
    let largest = speed.iter().map(|p| p.1).fold(0.0, f64::max);
    speed_turns(speed, 6, 0.02 * largest)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A front at constant speed c, released in equal steps, has speed c
    /// everywhere (F1 is exact for a linear X) and no turns.
    #[test]
    fn constant_speed_is_measured_exactly_and_has_no_turns() {
        let c = 35.0;
        let h = 0.0025;
        let releases: Vec<(f64, f64)> = (0..200)
            .map(|k| (0.01 + k as f64 * h / c, 0.2 + k as f64 * h))
            .collect();
        let v = front_speed(&releases, 5e-4);
        assert!(v.len() > 20);
        for (_, s) in &v {
            assert!((s - c).abs() < 1e-9 * c, "{s}");
        }
        assert!(speed_turns(&v, 6, 0.1).is_empty());
    }

    /// A front x = c t + a sin(ωt)/ω has speed c + a cos(ωt), which F1
    /// averages over w to c + a sinc(ωw/2) cos(ωt): the turns fall at the
    /// extrema of cos(ωt), one per half period, fast and slow alternating.
    #[test]
    fn an_oscillating_speed_gives_alternating_turns_at_its_extrema() {
        let (c, a) = (35.0, 5.0);
        let omega = 2.0 * std::f64::consts::PI / 6e-3;
        let releases: Vec<(f64, f64)> = (0..4000)
            .map(|k| {
                let t = k as f64 * 1e-5;
                (t, c * t + a * (omega * t).sin() / omega)
            })
            .collect();
        let w = 5e-4;
        let v = front_speed(&releases, w);
        let damp = (omega * w / 2.0).sin() / (omega * w / 2.0);
        for &(t, s) in &v {
            let exact = c + a * damp * (omega * t).cos();
            assert!((s - exact).abs() < 1e-3 * a, "t {t}: {s} vs {exact}");
        }
        let turns = speed_turns(&v, 6, 1.0);
        assert!(turns.len() >= 10, "{turns:?}");
        for pair in turns.windows(2) {
            assert_ne!(pair[0].kind, pair[1].kind);
            assert!((pair[1].time - pair[0].time - 3e-3).abs() < w, "{pair:?}");
        }
    }

    #[test]
    fn release_points_are_the_moves_of_the_front() {
        let ticks = [(0.1, 0.2), (0.2, 0.2), (0.3, 0.25), (0.4, 0.25), (0.5, 0.3)];
        assert_eq!(release_points(ticks), vec![(0.3, 0.25), (0.5, 0.3)]);
        assert!(release_points([(0.1, 0.2), (0.2, 0.2)]).is_empty());
    }

    #[test]
    fn too_few_points_give_nothing() {
        assert!(front_speed(&[], 1e-3).is_empty());
        assert!(front_speed(&[(0.0, 0.0)], 1e-3).is_empty());
        assert!(front_speed(&[(0.0, 0.0), (1.0, 1.0)], 0.0).is_empty());
        assert!(speed_turns(&[(0.0, 1.0)], 3, 0.1).is_empty());
    }
}
