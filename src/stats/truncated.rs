//! The discrete power law truncated on both sides, after Deluca & Corral,
//! "Fitting and goodness-of-fit test of non-truncated and truncated
//! power-law distributions", Acta Geophys. 61, 1351 (2013), hereafter D&C.
//!
//! **Model.** For a window `a = s_min ≤ s ≤ b = s_max`,
//!
//! ```text
//! p(s) = s^{−α} / Z(α),      Z(α) = Σ_{s=a}^{b} s^{−α}     (a finite sum, any α)
//! ```
//!
//! fitted to the `n` sizes inside the window (those outside are not part of
//! the model). ℓ(α) = −n ln Z − α Σ ln s_i is strictly concave (dℓ/dα =
//! n E_α[ln S] − Σ ln s_i, d²ℓ/dα² = −n Var_α(ln S)), so the MLE is the unique
//! root of E_α[ln S] = mean ln s_i, found by bisection-safeguarded Newton on
//! [[`ALPHA_FLOOR`], [`super::ALPHA_MAX`]]; σ_α = 1/√(n Var_α(ln S)). The sums
//! are exact finite sums below 2¹⁴ and Euler–Maclaurin beyond
//! (`super::sums`, ~10⁻¹³ relative).
//!
//! **Goodness of fit** (D&C §2.2). The KS distance between the empirical
//! and the fitted CDF on the window (the exact supremum over the integers,
//! as in [`super::powerlaw`]); its Monte Carlo p-value draws `replicates`
//! synthetic samples of `n` sizes from the fitted law (exact sampler), re-fits
//! α with the same (a, b) and counts the fraction whose KS distance is at
//! least the observed one. Replicate `i` uses `Pcg64::new(seed, i)`, so the
//! result does not depend on the number of threads.
//!
//! **Window** ([`select_window`]). D&C scan a and b over a grid, keep the
//! windows whose p exceeds a threshold and take the one with the largest
//! log(b/a). We do the same on the logarithmic grid ⌈10^{k/g}⌉ (plus the
//! largest size as a candidate b), windows of at least `min_decades` decades
//! and `min_points` sizes, visited from the widest down (ties: more sizes
//! first, then smaller a) and stop at the first whose p exceeds the
//! threshold — the same answer as D&C's "largest log(b/a) among the
//! accepted", without the p-values of narrower windows. As D&C note, p of
//! the selected window is optimistic: the window was chosen because it
//! passes.

use super::error::FitError;
use super::sums::{EM_START, LOG_WEIGHTS, weighted_sums};
use rand::{Rng, RngExt};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::Serialize;

/// Smallest exponent of the truncated fit (a bounded support allows α ≤ 1; below 0 the law would rise).
pub const ALPHA_FLOOR: f64 = 0.0;

/// Fewest sizes in a window for a fit.
pub const MIN_WINDOW_POINTS: usize = 10;

/// Newton's relative stopping tolerance for α.
const ALPHA_TOLERANCE: f64 = 1e-12;

/// Distinct sizes of a sample with their multiplicities, increasing.
#[derive(Debug, Clone)]
pub(crate) struct Counts {
    /// Distinct values.
    pub values: Vec<u64>,
    /// Multiplicities.
    pub counts: Vec<u64>,
    /// Total Σ counts.
    pub n: usize,
}

impl Counts {
    /// Exact sup over the integers of |S − F| between the empirical CDF S
    /// of these counts and a discrete law's CDF F (checked at each value
    /// and just below it).
    pub(crate) fn ks_distance(&self, cdf: impl Fn(u64) -> f64) -> f64 {
        let n = self.n as f64;
        let (mut cum, mut below, mut d) = (0u64, 0.0f64, 0.0f64);
        for (&x, &c) in self.values.iter().zip(&self.counts) {
            d = d.max((below - cdf(x - 1)).abs());
            cum += c;
            let here = cum as f64 / n;
            d = d.max((here - cdf(x)).abs());
            below = here;
        }
        d
    }

    /// Counts of the sizes in [lo, hi] (zeros never count).
    pub fn in_range(sizes: &[u64], lo: u64, hi: u64) -> Self {
        let mut sorted: Vec<u64> = sizes
            .iter()
            .copied()
            .filter(|&x| x >= lo.max(1) && x <= hi)
            .collect();
        sorted.sort_unstable();
        let n = sorted.len();
        let (mut values, mut counts): (Vec<u64>, Vec<u64>) = (Vec::new(), Vec::new());
        for x in sorted {
            match (values.last(), counts.last_mut()) {
                (Some(&v), Some(c)) if v == x => *c += 1,
                _ => {
                    values.push(x);
                    counts.push(1);
                }
            }
        }
        Self { values, counts, n }
    }

    /// Σ count · ln value.
    pub fn sum_ln(&self) -> f64 {
        self.values
            .iter()
            .zip(&self.counts)
            .map(|(&v, &c)| c as f64 * (v as f64).ln())
            .sum()
    }
}

/// The discrete power law s^{−α}/Z on [lo, hi]: pmf, CDF and an exact sampler.
#[derive(Debug, Clone)]
pub struct TruncatedPowerLaw {
    /// Exponent.
    alpha: f64,
    /// Lower end.
    lo: u64,
    /// Upper end.
    hi: u64,
    /// ln Z.
    ln_z: f64,
    /// `cumulative[k]` = P(S ≤ lo + k) for lo + k < min(hi + 1, EM_START).
    cumulative: Vec<f64>,
}

impl TruncatedPowerLaw {
    /// The law for `alpha` ≥ ALPHA_FLOOR (finite) on 1 ≤ lo ≤ hi; None otherwise.
    pub fn new(alpha: f64, lo: u64, hi: u64) -> Option<Self> {
        if !(alpha.is_finite() && alpha >= ALPHA_FLOOR) || lo == 0 || hi < lo {
            return None;
        }
        let [z] = weighted_sums(alpha, 0.0, lo, Some(hi), &[LOG_WEIGHTS[0]]);
        let direct_end = hi.min(EM_START.max(lo) - 1);
        let mut cumulative = Vec::new();
        let mut acc = 0.0;
        for s in lo..=direct_end {
            acc += (s as f64).powf(-alpha) / z;
            cumulative.push(acc);
        }
        if direct_end == hi
            && let Some(last) = cumulative.last_mut()
        {
            *last = 1.0;
        }
        Some(Self {
            alpha,
            lo,
            hi,
            ln_z: z.ln(),
            cumulative,
        })
    }

    /// The exponent α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// ln p(s) (−∞ outside [lo, hi]).
    pub fn log_pmf(&self, s: u64) -> f64 {
        if s < self.lo || s > self.hi {
            return f64::NEG_INFINITY;
        }
        -self.alpha * (s as f64).ln() - self.ln_z
    }

    /// P(S ≤ x): 0 below lo, 1 from hi on.
    pub fn cdf(&self, x: u64) -> f64 {
        if x < self.lo {
            return 0.0;
        }
        if x >= self.hi {
            return 1.0;
        }
        let k = (x - self.lo) as usize;
        if k < self.cumulative.len() {
            return self.cumulative[k];
        }
        let [tail] = weighted_sums(self.alpha, 0.0, x + 1, Some(self.hi), &[LOG_WEIGHTS[0]]);
        1.0 - tail / self.ln_z.exp()
    }

    /// One exact draw: inversion of the tabulated CDF below EM_START; beyond, ⌊Y⌋ of the continuous y^{−α} on [c, hi + 1) accepted with probability s^{−α}/(M ∫_s^{s+1} y^{−α} dy), M = (1 + 1/c)^α.
    pub fn sample(&self, rng: &mut impl Rng) -> u64 {
        let u: f64 = rng.random();
        let direct_mass = self.cumulative.last().copied().unwrap_or(0.0);
        if u < direct_mass {
            let k = self.cumulative.partition_point(|&c| c <= u);
            return self.lo + k.min(self.cumulative.len() - 1) as u64;
        }
        let c = (self.lo + self.cumulative.len() as u64) as f64;
        let top = self.hi as f64 + 1.0;
        let beta = 1.0 - self.alpha;
        let span = (top / c).ln();
        let bound = (1.0 + 1.0 / c).powf(self.alpha);
        loop {
            let v: f64 = rng.random();
            let y = if beta.abs() < 1e-12 {
                c * (v * span).exp()
            } else {
                c * ((v * (beta * span).exp_m1()).ln_1p() / beta).exp()
            };
            let s = y.floor();
            if s < c || s > self.hi as f64 {
                continue;
            }
            // ∫_s^{s+1} y^{−α} dy / s^{−α} = s [(1 + 1/s)^{1−α} − 1]/(1 − α), or s ln(1 + 1/s) at α = 1.
            let ratio = if beta.abs() < 1e-12 {
                s * (1.0 / s).ln_1p()
            } else {
                s * (beta * (1.0 / s).ln_1p()).exp_m1() / beta
            };
            let accept = 1.0 / (bound * ratio);
            if rng.random::<f64>() < accept {
                return s as u64;
            }
        }
    }
}

/// Maximum-likelihood truncated power law on a window [smin, smax] (D&C).
#[derive(Debug, Clone, Serialize)]
pub struct TruncatedFit {
    /// MLE of α.
    pub alpha: f64,
    /// 1/√(n Var_α(ln S)), the Fisher standard error of α.
    pub alpha_stderr: f64,
    /// True if α stopped at ALPHA_FLOOR or ALPHA_MAX.
    pub alpha_at_bound: bool,
    /// Lower end of the window.
    pub smin: u64,
    /// Upper end of the window.
    pub smax: u64,
    /// Sizes inside the window.
    pub n: usize,
    /// Positive sizes in the whole input.
    pub n_total: usize,
    /// KS distance between the empirical and fitted CDFs on the window.
    pub ks_distance: f64,
    /// ℓ(α) = −n ln Z − α Σ ln s_i.
    pub log_likelihood: f64,
}

/// Fits α of the power law truncated to [smin, smax] to the sizes inside it (exact MLE, module docs).
pub fn fit_truncated(sizes: &[u64], smin: u64, smax: u64) -> Result<TruncatedFit, FitError> {
    if smin == 0 || smax < smin {
        return Err(FitError::InvalidWindow { smin, smax });
    }
    let counts = Counts::in_range(sizes, smin, smax);
    let n_total = sizes.iter().filter(|&&x| x > 0).count();
    fit_counts(&counts, smin, smax, n_total)
}

/// The fit on pre-counted sizes of the window.
fn fit_counts(
    counts: &Counts,
    smin: u64,
    smax: u64,
    n_total: usize,
) -> Result<TruncatedFit, FitError> {
    if counts.n < MIN_WINDOW_POINTS {
        return Err(FitError::TooFewPoints {
            n: counts.n,
            needed: MIN_WINDOW_POINTS,
            smin,
            smax,
        });
    }
    if counts.values.len() < 2 {
        return Err(FitError::SingleValue {
            value: counts.values[0],
        });
    }
    let n = counts.n as f64;
    let sum_ln = counts.sum_ln();
    let (alpha, at_bound) = solve_alpha(smin, smax, sum_ln / n);
    let [z, m1, m2] = weighted_sums(alpha, 0.0, smin, Some(smax), &LOG_WEIGHTS);
    let var = m2 / z - (m1 / z).powi(2);
    let law = TruncatedPowerLaw::new(alpha, smin, smax).expect("α within its bounds");
    Ok(TruncatedFit {
        alpha,
        alpha_stderr: 1.0 / (n * var).sqrt(),
        alpha_at_bound: at_bound,
        smin,
        smax,
        n: counts.n,
        n_total,
        ks_distance: counts.ks_distance(|x| law.cdf(x)),
        log_likelihood: -n * z.ln() - alpha * sum_ln,
    })
}

/// Root of E_α[ln S] = mean_ln on [ALPHA_FLOOR, ALPHA_MAX] by bisection-safeguarded Newton; (α, at a bound).
fn solve_alpha(lo: u64, hi: u64, mean_ln: f64) -> (f64, bool) {
    let moments = |a: f64| {
        let [z, m1, m2] = weighted_sums(a, 0.0, lo, Some(hi), &LOG_WEIGHTS);
        let e = m1 / z;
        (e - mean_ln, m2 / z - e * e)
    };
    let (mut a_lo, mut a_hi) = (ALPHA_FLOOR, super::ALPHA_MAX);
    // The score E_α[ln S] − mean_ln decreases in α.
    if moments(a_lo).0 <= 0.0 {
        return (a_lo, true);
    }
    if moments(a_hi).0 >= 0.0 {
        return (a_hi, true);
    }
    let mut alpha = 1.5;
    for _ in 0..200 {
        let (score, var) = moments(alpha);
        if score > 0.0 {
            a_lo = alpha;
        } else {
            a_hi = alpha;
        }
        let newton = alpha + score / var;
        let next = if newton.is_finite() && newton > a_lo && newton < a_hi {
            newton
        } else {
            0.5 * (a_lo + a_hi)
        };
        let done = (next - alpha).abs() <= ALPHA_TOLERANCE * alpha.max(1.0)
            || a_hi - a_lo <= ALPHA_TOLERANCE;
        alpha = next;
        if done {
            break;
        }
    }
    (alpha, false)
}

/// Monte Carlo goodness of fit of a truncated fit (D&C §2.2).
#[derive(Debug, Clone, Serialize)]
pub struct TruncatedGof {
    /// The fit tested.
    pub fit: TruncatedFit,
    /// Fraction of replicates with KS ≥ the observed KS.
    pub p_value: f64,
    /// √(p(1 − p)/m).
    pub p_value_stderr: f64,
    /// Replicates m.
    pub replicates: usize,
    /// Seed of the replicate streams.
    pub seed: u64,
}

/// Monte Carlo p-value of `fit`: `replicates` samples of fit.n sizes from the fitted law, each re-fitted on the same window, stream i = Pcg64::new(seed, i).
pub fn truncated_p_value(fit: &TruncatedFit, replicates: usize, seed: u64) -> TruncatedGof {
    let law = TruncatedPowerLaw::new(fit.alpha, fit.smin, fit.smax).expect("a fitted law");
    let distances: Vec<Option<f64>> = (0..replicates)
        .into_par_iter()
        .map(|i| {
            let mut rng = Pcg64::new(u128::from(seed), i as u128);
            let synthetic: Vec<u64> = (0..fit.n).map(|_| law.sample(&mut rng)).collect();
            let counts = Counts::in_range(&synthetic, fit.smin, fit.smax);
            fit_counts(&counts, fit.smin, fit.smax, fit.n)
                .ok()
                .map(|f| f.ks_distance)
        })
        .collect();
    let fitted: Vec<f64> = distances.into_iter().flatten().collect();
    let m = fitted.len();
    let exceed = fitted.iter().filter(|&&d| d >= fit.ks_distance).count();
    let p = if m == 0 {
        f64::NAN
    } else {
        exceed as f64 / m as f64
    };
    TruncatedGof {
        fit: fit.clone(),
        p_value: p,
        p_value_stderr: (p * (1.0 - p) / m as f64).sqrt(),
        replicates,
        seed,
    }
}

/// Settings of the window search [`select_window`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowSearchOptions {
    /// Grid points per decade for smin and smax (⌈10^{k/g}⌉).
    pub grid_per_decade: u32,
    /// Smallest log10(smax/smin) of a window.
    pub min_decades: f64,
    /// Fewest sizes in a window.
    pub min_points: usize,
    /// A window is accepted when its p-value exceeds this.
    pub p_threshold: f64,
    /// Monte Carlo replicates per tested window.
    pub replicates: usize,
    /// Seed of the replicate streams (the same for every window).
    pub seed: u64,
}

impl Default for WindowSearchOptions {
    /// 5 per decade, ≥ 1 decade, ≥ 100 sizes, p > 0.1 (CSN's level, as in `figure`), 200 replicates, seed 0.
    fn default() -> Self {
        Self {
            grid_per_decade: 5,
            min_decades: 1.0,
            min_points: 100,
            p_threshold: 0.1,
            replicates: 200,
            seed: 0,
        }
    }
}

/// One window the search tested.
#[derive(Debug, Clone, Serialize)]
pub struct TestedWindow {
    /// Lower end.
    pub smin: u64,
    /// Upper end.
    pub smax: u64,
    /// Sizes inside.
    pub n: usize,
    /// Fitted α.
    pub alpha: f64,
    /// KS distance.
    pub ks_distance: f64,
    /// Monte Carlo p.
    pub p_value: f64,
}

/// Outcome of the D&C window search.
#[derive(Debug, Clone, Serialize)]
pub struct WindowSearch {
    /// The widest accepted window with its fit and p (None if no window passed).
    pub selected: Option<TruncatedGof>,
    /// Every window tested, widest first (the last one is the selected one when there is one).
    pub tested: Vec<TestedWindow>,
    /// Candidate windows on the grid (tested or not).
    pub candidates: usize,
    /// The settings used.
    pub options: WindowSearchOptions,
}

/// The widest window [smin, smax] on the logarithmic grid whose truncated fit has Monte Carlo p > threshold (D&C, module docs).
pub fn select_window(
    sizes: &[u64],
    options: &WindowSearchOptions,
) -> Result<WindowSearch, FitError> {
    let all = Counts::in_range(sizes, 1, u64::MAX);
    let no_window = FitError::NoCandidateWindow {
        min_decades: options.min_decades,
        min_points: options.min_points,
    };
    let Some(&max) = all.values.last() else {
        return Err(no_window);
    };
    let g = f64::from(options.grid_per_decade.max(1));
    let mut grid: Vec<u64> = Vec::new();
    for k in 0.. {
        let e = 10f64.powf(f64::from(k) / g).ceil();
        if e > max as f64 {
            break;
        }
        let e = e as u64;
        if grid.last() != Some(&e) {
            grid.push(e);
        }
    }
    if grid.last() != Some(&max) {
        grid.push(max);
    }
    // Prefix counts to get n(a, b) by binary search.
    let mut prefix = vec![0u64; all.values.len() + 1];
    for (k, c) in all.counts.iter().enumerate() {
        prefix[k + 1] = prefix[k] + c;
    }
    let count_in = |a: u64, b: u64| {
        let i = all.values.partition_point(|&v| v < a);
        let j = all.values.partition_point(|&v| v <= b);
        ((prefix[j] - prefix[i]) as usize, j.saturating_sub(i))
    };
    let mut windows: Vec<(f64, usize, u64, u64)> = Vec::new();
    for (i, &a) in grid.iter().enumerate() {
        for &b in &grid[i + 1..] {
            let span = (b as f64 / a as f64).log10();
            let (n, distinct) = count_in(a, b);
            if span + 1e-12 >= options.min_decades
                && n >= options.min_points.max(MIN_WINDOW_POINTS)
                && distinct >= 2
            {
                windows.push((span, n, a, b));
            }
        }
    }
    if windows.is_empty() {
        return Err(no_window);
    }
    windows.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.cmp(&x.1)).then(x.2.cmp(&y.2)));
    let mut tested = Vec::new();
    let mut selected = None;
    for &(_, _, a, b) in &windows {
        let fit = fit_truncated(sizes, a, b)?;
        let gof = truncated_p_value(&fit, options.replicates, options.seed);
        tested.push(TestedWindow {
            smin: a,
            smax: b,
            n: fit.n,
            alpha: fit.alpha,
            ks_distance: fit.ks_distance,
            p_value: gof.p_value,
        });
        if gof.p_value > options.p_threshold {
            selected = Some(gof);
            break;
        }
    }
    Ok(WindowSearch {
        selected,
        tested,
        candidates: windows.len(),
        options: *options,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// n exact draws of the truncated law from stream (seed, 0).
    fn sample(alpha: f64, lo: u64, hi: u64, n: usize, seed: u64) -> Vec<u64> {
        let law = TruncatedPowerLaw::new(alpha, lo, hi).expect("law");
        let mut rng = Pcg64::new(u128::from(seed), 0);
        (0..n).map(|_| law.sample(&mut rng)).collect()
    }

    #[test]
    fn sampler_reproduces_the_pmf() {
        // Across the tabulated part and the rejection part beyond EM_START:
        // the fraction of draws in [lo, x] against the CDF, within 4 binomial
        // standard errors √(F(1−F)/n).
        for &(alpha, lo, hi) in &[(1.5, 1, 1000), (1.0, 5, 1_000_000), (2.2, 20_000, 400_000)] {
            let law = TruncatedPowerLaw::new(alpha, lo, hi).expect("law");
            let n = 40_000;
            let draws = sample(alpha, lo, hi, n, 11);
            assert!(draws.iter().all(|&s| (lo..=hi).contains(&s)));
            for x in [lo, lo + 1, 2 * lo + 3, 30_000, hi / 3, hi - 1] {
                let f = law.cdf(x);
                let emp = draws.iter().filter(|&&s| s <= x).count() as f64 / n as f64;
                let se = (f * (1.0 - f) / n as f64).sqrt().max(1e-12);
                assert!(
                    (emp - f).abs() < 4.0 * se + 1e-12,
                    "α {alpha} [{lo},{hi}] x {x}: empirical {emp} vs F {f}"
                );
            }
        }
    }

    // Tolerance for α: the MLE is asymptotically normal with the Fisher
    // error it reports, so |z| < 3.5 fails a correct fitter with probability
    // 5·10⁻⁴ per case; a wrong normalisation (e.g. the infinite ζ instead of
    // the finite sum, which gives α ≈ 1.7 for the first case) fails by many σ.
    const Z_MAX: f64 = 3.5;

    #[test]
    fn recovers_alpha_across_regimes() {
        for &(alpha, lo, hi, n, seed) in &[
            (1.5, 1, 1000, 5000, 1),
            (0.8, 10, 100_000, 5000, 2),
            (1.0, 3, 3_000_000, 8000, 3),
            (2.5, 5, 10_000, 5000, 4),
        ] {
            let sizes = sample(alpha, lo, hi, n, seed);
            let fit = fit_truncated(&sizes, lo, hi).expect("fit");
            let z = (fit.alpha - alpha) / fit.alpha_stderr;
            eprintln!("α {alpha} [{lo}, {hi}]: {fit:?}, z {z:.2}");
            assert_eq!(fit.n, n);
            assert!(!fit.alpha_at_bound);
            assert!(z.abs() < Z_MAX, "α {alpha}: fitted {} (z {z})", fit.alpha);
            // The fitted ℓ is the maximum of the exact likelihood.
            let ll = |a: f64| {
                let law = TruncatedPowerLaw::new(a, lo, hi).expect("law");
                sizes.iter().map(|&s| law.log_pmf(s)).sum::<f64>()
            };
            let l0 = ll(fit.alpha);
            assert!((l0 - fit.log_likelihood).abs() < 1e-8 * l0.abs());
            assert!(ll(fit.alpha + 1e-3) < l0 && ll(fit.alpha - 1e-3) < l0);
        }
    }

    #[test]
    fn monte_carlo_p_accepts_the_true_law_and_rejects_a_wrong_one() {
        let sizes = sample(1.5, 1, 1000, 3000, 5);
        let fit = fit_truncated(&sizes, 1, 1000).expect("fit");
        let gof = truncated_p_value(&fit, 200, 9);
        eprintln!("true law: p = {}", gof.p_value);
        // Under the model p is uniform: p > 0.01 fails with probability 1 %.
        assert!(gof.p_value > 0.01, "{gof:?}");
        // Same seed, same answer, regardless of rayon's scheduling.
        assert_eq!(truncated_p_value(&fit, 200, 9).p_value, gof.p_value);
        // A geometric sample on the same window is no power law: p = 0.
        let mut rng = Pcg64::new(3, 0);
        let geometric: Vec<u64> = (0..3000)
            .map(|_| 1 + (rng.random::<f64>().ln() / 0.97f64.ln()).floor() as u64)
            .filter(|&s| s <= 1000)
            .collect();
        let bad = fit_truncated(&geometric, 1, 1000).expect("fit");
        let gof = truncated_p_value(&bad, 200, 9);
        eprintln!("geometric: α {} p = {}", bad.alpha, gof.p_value);
        assert!(gof.p_value < 0.01, "{gof:?}");
    }

    #[test]
    fn window_search_finds_the_power_law_range() {
        // A power law α = 1.5 on [10, 3000] (70 %), a flat body on 1..=9
        // (20 %) and a geometric bump beyond 3000 (10 %): the widest
        // accepted window must sit inside the true range, give α within
        // Z_MAX errors, and span most of it (≥ 1.5 of its 2.5 decades).
        let law = TruncatedPowerLaw::new(1.5, 10, 3000).expect("law");
        let mut rng = Pcg64::new(21, 0);
        let sizes: Vec<u64> = (0..8000)
            .map(|_| {
                let u: f64 = rng.random();
                if u < 0.2 {
                    rng.random_range(1..10u64)
                } else if u < 0.3 {
                    3001 + (rng.random::<f64>().ln() / 0.999f64.ln()).floor() as u64
                } else {
                    law.sample(&mut rng)
                }
            })
            .collect();
        let options = WindowSearchOptions {
            replicates: 100,
            ..WindowSearchOptions::default()
        };
        let search = select_window(&sizes, &options).expect("search");
        let chosen = search.selected.as_ref().expect("a window passes");
        eprintln!(
            "tested {} of {}: {:?}",
            search.tested.len(),
            search.candidates,
            chosen.fit
        );
        let f = &chosen.fit;
        assert!(f.smin >= 7 && f.smax <= 4000, "{f:?}");
        assert!((f.smax as f64 / f.smin as f64).log10() >= 1.5, "{f:?}");
        let z = (f.alpha - 1.5) / f.alpha_stderr;
        assert!(z.abs() < Z_MAX, "{f:?} z {z}");
        assert!(chosen.p_value > options.p_threshold);
        // Every wider window tested before it was rejected.
        for t in &search.tested[..search.tested.len() - 1] {
            assert!(t.p_value <= options.p_threshold, "{t:?}");
        }
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert!(matches!(
            fit_truncated(&[1, 2, 3], 5, 2),
            Err(FitError::InvalidWindow { .. })
        ));
        assert!(matches!(
            fit_truncated(&[1, 2, 3], 1, 10),
            Err(FitError::TooFewPoints { n: 3, .. })
        ));
        assert!(matches!(
            fit_truncated(&[4; 20], 1, 10),
            Err(FitError::SingleValue { value: 4 })
        ));
        assert!(matches!(
            select_window(&[], &WindowSearchOptions::default()),
            Err(FitError::NoCandidateWindow { .. })
        ));
    }
}
