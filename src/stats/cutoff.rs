//! The discrete power law with an exponential cut-off and its
//! likelihood-ratio tests against the pure and the truncated power law
//! (CSN §5 and Table 2.1; PHYSICS.md §6 "Finite-size scaling and cut-off
//! fits").
//!
//! **Model.** For s ≥ s_min,
//!
//! ```text
//! p(s) = s^{−α} e^{−λ s} / Z(α, λ),      Z = Σ_{s ≥ s_min} s^{−α} e^{−λ s},
//! ```
//!
//! with λ ≥ 0 (λ = 0 is the pure power law, which needs α > 1). Z and the
//! moments below are the sums of `super::sums`: exact direct sums up to
//! 2¹⁴, or until the terms fall below e^{−100} of the largest, and
//! Euler–Maclaurin beyond, with a truncation error below 2·10⁻¹² relative.
//!
//! **MLE.** The law is an exponential family in (α, λ) with sufficient
//! statistics (−Σ ln s, −Σ s), so ℓ = −n ln Z − α Σ ln s_i − λ Σ s_i is
//! strictly concave, with gradient n(E[ln S] − mean ln s, E\[S\] − mean s) and
//! Hessian −n Cov(ln S, S). The maximum on λ ≥ 0 is either on the boundary
//! λ = 0 — exactly when the pure power law's MLE α̂ > 2 and its mean
//! E\[S\] = ζ(α̂ − 1, s_min)/ζ(α̂, s_min) does not exceed the sample mean (the
//! KKT conditions) — or interior, found by Newton's method with Armijo
//! backtracking kept inside λ > 0. Standard errors come from the inverse
//! Fisher matrix (n Cov)⁻¹.
//!
//! **Against the pure power law** (nested: λ = 0). We use the likelihood
//! ratio R = ℓ_cut − ℓ_pl ≥ 0 with Wilks' theorem, corrected for the null
//! value lying on the boundary of the parameter space (Self & Liang, JASA
//! 82, 605 (1987); Chernoff 1954): 2R is distributed as ½χ²₀ + ½χ²₁, so
//! p = ½ erfc(√R). Vuong's non-nested test is not used here because under
//! the null the two models coincide, the pointwise differences vanish and
//! its normal limit fails; CSN §5.1 (and the `powerlaw` package,
//! `nested=True`) use the uncorrected χ²₁ p = erfc(√R), reported alongside
//! (twice ours).
//!
//! **Against the truncated power law** (non-nested). Both models on the same
//! tail s ≥ s_min: the truncated one on [s_min, s_max] with s_max the largest
//! size (its maximum-likelihood upper end, so no tail point is impossible),
//! compared by Vuong's test ([`super::vuong_test`]); R > 0 favours the
//! exponential cut-off.

use super::alternatives::{Verdict, VuongTest, vuong_test};
use super::error::FitError;
use super::powerlaw::{PowerLawFit, fit_alpha};
use super::special::erfc;
use super::sums::{CUTOFF_WEIGHTS, EM_START, LOG_WEIGHTS, weighted_sums};
use super::truncated::{Counts, MIN_WINDOW_POINTS, TruncatedFit, TruncatedPowerLaw, fit_truncated};
use super::zeta::hurwitz_zeta;
use serde::Serialize;

/// Bounds of α for the cut-off fit (α < 0 would make p rise before the cut-off).
const ALPHA_RANGE: (f64, f64) = (0.0, super::ALPHA_MAX);

/// Newton stops once the Newton decrement g·(−H)⁻¹g falls below this (nats).
const DECREMENT_TOLERANCE: f64 = 1e-12;

/// The law s^{−α} e^{−λs}/Z on s ≥ s_min.
#[derive(Debug, Clone)]
pub struct CutoffPowerLaw {
    /// Exponent.
    alpha: f64,
    /// Cut-off rate (> 0, or 0 with α > 1).
    lambda: f64,
    /// Lower end.
    smin: u64,
    /// ln Z.
    ln_z: f64,
    /// `cumulative[k]` = P(S ≤ smin + k) for smin + k < EM_START.
    cumulative: Vec<f64>,
}

impl CutoffPowerLaw {
    /// The law for finite α ≥ 0 and λ > 0 (or λ = 0 with α > 1), smin ≥ 1; None otherwise.
    pub fn new(alpha: f64, lambda: f64, smin: u64) -> Option<Self> {
        let ok = alpha.is_finite()
            && alpha >= 0.0
            && lambda.is_finite()
            && (lambda > 0.0 || (lambda == 0.0 && alpha > 1.0))
            && smin >= 1;
        if !ok {
            return None;
        }
        let [z] = weighted_sums(alpha, lambda, smin, None, &[LOG_WEIGHTS[0]]);
        if !(z.is_finite() && z > 0.0) {
            return None;
        }
        let mut cumulative = Vec::new();
        let mut acc = 0.0;
        for s in smin..EM_START.max(smin) {
            acc += (-alpha * (s as f64).ln() - lambda * s as f64).exp() / z;
            cumulative.push(acc);
        }
        Some(Self {
            alpha,
            lambda,
            smin,
            ln_z: z.ln(),
            cumulative,
        })
    }

    /// ln p(s) (−∞ below smin).
    pub fn log_pmf(&self, s: u64) -> f64 {
        if s < self.smin {
            return f64::NEG_INFINITY;
        }
        -self.alpha * (s as f64).ln() - self.lambda * s as f64 - self.ln_z
    }

    /// P(S ≤ x).
    pub fn cdf(&self, x: u64) -> f64 {
        if x < self.smin {
            return 0.0;
        }
        let k = (x - self.smin) as usize;
        if k < self.cumulative.len() {
            return self.cumulative[k];
        }
        let [tail] = weighted_sums(self.alpha, self.lambda, x + 1, None, &[LOG_WEIGHTS[0]]);
        1.0 - tail / self.ln_z.exp()
    }
}

/// Maximum-likelihood power law with exponential cut-off on the tail s ≥ smin.
#[derive(Debug, Clone, Serialize)]
pub struct CutoffFit {
    /// MLE of α.
    pub alpha: f64,
    /// MLE of λ (0 when the maximum is the pure power law).
    pub lambda: f64,
    /// Standard error of α from the inverse Fisher matrix.
    pub alpha_stderr: f64,
    /// Standard error of λ from the inverse Fisher matrix (NaN when λ = 0 on the boundary).
    pub lambda_stderr: f64,
    /// True when the maximum lies on λ = 0.
    pub lambda_at_zero: bool,
    /// True when α stopped at a bound of its search range.
    pub alpha_at_bound: bool,
    /// Lower end of the tail.
    pub smin: u64,
    /// Sizes in the tail.
    pub n_tail: usize,
    /// Positive sizes in the whole input.
    pub n_total: usize,
    /// ℓ(α, λ) at the maximum.
    pub log_likelihood: f64,
    /// KS distance between the empirical and fitted tail CDFs.
    pub ks_distance: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// The six sums [z, Σ ln, Σ ln², Σ s, Σ s ln, Σ s²] (weights of p up to 1/Z).
fn moments(alpha: f64, lambda: f64, smin: u64) -> [f64; 6] {
    weighted_sums(alpha, lambda, smin, None, &CUTOFF_WEIGHTS)
}

/// ℓ, gradient and Hessian of the tail log-likelihood at (α, λ), λ > 0.
struct Local {
    /// Log-likelihood.
    ell: f64,
    /// (∂ℓ/∂α, ∂ℓ/∂λ).
    grad: [f64; 2],
    /// Fisher matrix n Cov(ln S, S) = −Hessian: [[a, b], [b, c]].
    fisher: [f64; 3],
}

/// Fits the power law with exponential cut-off to the sizes ≥ smin (exact discrete MLE, module docs).
pub fn fit_cutoff(sizes: &[u64], smin: u64) -> Result<CutoffFit, FitError> {
    if smin == 0 {
        return Err(FitError::InvalidWindow {
            smin,
            smax: u64::MAX,
        });
    }
    let counts = Counts::in_range(sizes, smin, u64::MAX);
    if counts.n < MIN_WINDOW_POINTS {
        return Err(FitError::TooFewPoints {
            n: counts.n,
            needed: MIN_WINDOW_POINTS,
            smin,
            smax: u64::MAX,
        });
    }
    if counts.values.len() < 2 {
        return Err(FitError::SingleValue {
            value: counts.values[0],
        });
    }
    let n_total = sizes.iter().filter(|&&x| x > 0).count();
    let n = counts.n as f64;
    let sum_ln = counts.sum_ln();
    let sum_s: f64 = counts
        .values
        .iter()
        .zip(&counts.counts)
        .map(|(&v, &c)| c as f64 * v as f64)
        .sum();
    let (mean_ln, mean_s) = (sum_ln / n, sum_s / n);

    // The boundary λ = 0 (KKT): pure power-law MLE α̂ > 2 with E[S] ≤ mean s.
    if let Some(pl) = fit_alpha(sizes, smin)
        && pl.alpha > 2.0
        && pl.alpha < super::ALPHA_MAX
    {
        let q = smin as f64;
        let mean_model = hurwitz_zeta(pl.alpha - 1.0, q) / hurwitz_zeta(pl.alpha, q);
        if mean_model <= mean_s {
            let law = CutoffPowerLaw::new(pl.alpha, 0.0, smin).expect("α > 1");
            return Ok(CutoffFit {
                alpha: pl.alpha,
                lambda: 0.0,
                alpha_stderr: pl.alpha_stderr,
                lambda_stderr: f64::NAN,
                lambda_at_zero: true,
                alpha_at_bound: false,
                smin,
                n_tail: counts.n,
                n_total,
                log_likelihood: pl.log_likelihood,
                ks_distance: counts.ks_distance(|x| law.cdf(x)),
                iterations: 0,
            });
        }
    }

    let local = |alpha: f64, lambda: f64| -> Local {
        let [z, l1, l2, s1, sl, s2] = moments(alpha, lambda, smin);
        let (el, es) = (l1 / z, s1 / z);
        Local {
            ell: -n * z.ln() - alpha * sum_ln - lambda * sum_s,
            grad: [n * (el - mean_ln), n * (es - mean_s)],
            fisher: [
                n * (l2 / z - el * el),
                n * (sl / z - el * es),
                n * (s2 / z - es * es),
            ],
        }
    };
    let (mut alpha, mut lambda) = (1.5, 1.0 / mean_s);
    let mut here = local(alpha, lambda);
    let mut iterations = 0;
    for _ in 0..500 {
        iterations += 1;
        let [a, b, c] = here.fisher;
        let det = a * c - b * b;
        // Newton direction (n Cov)⁻¹ g, an ascent direction.
        let mut d = [
            (c * here.grad[0] - b * here.grad[1]) / det,
            (a * here.grad[1] - b * here.grad[0]) / det,
        ];
        if !(d[0].is_finite() && d[1].is_finite()) {
            // Degenerate curvature: a gradient step scaled by the diagonal.
            d = [here.grad[0] / a, here.grad[1] / c];
        }
        let decrement = d[0] * here.grad[0] + d[1] * here.grad[1];
        if decrement < DECREMENT_TOLERANCE {
            break;
        }
        let mut t = 1.0;
        let mut moved = false;
        for _ in 0..60 {
            let (na, nl) = (
                (alpha + t * d[0]).clamp(ALPHA_RANGE.0, ALPHA_RANGE.1),
                lambda + t * d[1],
            );
            if nl > 0.0 {
                let next = local(na, nl);
                if next.ell.is_finite() && next.ell >= here.ell + 1e-4 * t * decrement {
                    (alpha, lambda, here) = (na, nl, next);
                    moved = true;
                    break;
                }
            }
            t *= 0.5;
        }
        if !moved {
            break;
        }
    }
    let [a, b, c] = here.fisher;
    let det = a * c - b * b;
    let law = CutoffPowerLaw::new(alpha, lambda, smin).expect("λ > 0");
    Ok(CutoffFit {
        alpha,
        lambda,
        alpha_stderr: (c / det).sqrt(),
        lambda_stderr: (a / det).sqrt(),
        lambda_at_zero: false,
        alpha_at_bound: alpha <= ALPHA_RANGE.0 || alpha >= ALPHA_RANGE.1,
        smin,
        n_tail: counts.n,
        n_total,
        log_likelihood: here.ell,
        ks_distance: counts.ks_distance(|x| law.cdf(x)),
        iterations,
    })
}

/// Likelihood-ratio test of the cut-off against the nested pure power law (λ = 0 on the boundary).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct NestedTest {
    /// R = ℓ_cutoff − ℓ_power_law ≥ 0.
    pub ratio: f64,
    /// ½ erfc(√R): Wilks with the boundary correction of Self & Liang (1987); small p favours the cut-off.
    pub p_value: f64,
    /// erfc(√R), the uncorrected χ²₁ p of CSN §5.1 and the `powerlaw` package (nested=True).
    pub p_value_uncorrected: f64,
}

/// The cut-off fit with its two likelihood-ratio tests on the tail s ≥ smin.
#[derive(Debug, Clone, Serialize)]
pub struct CutoffComparison {
    /// The cut-off fit.
    pub cutoff: CutoffFit,
    /// The pure power law on the same tail (CSN exact discrete MLE).
    pub power_law: PowerLawFit,
    /// Cut-off against the pure power law.
    pub vs_power_law: NestedTest,
    /// The power law truncated to [smin, largest size] on the same tail.
    pub truncated: TruncatedFit,
    /// Vuong's test, cut-off against truncated (R > 0 favours the cut-off).
    pub vs_truncated: VuongTest,
    /// "power_law" = the exponential cut-off wins, "alternative" = the truncated law wins, at Vuong p < 0.1.
    pub vs_truncated_verdict: Verdict,
}

/// Fits the cut-off, pure and truncated power laws to the sizes ≥ smin and compares them (module docs).
pub fn compare_cutoff(sizes: &[u64], smin: u64) -> Result<CutoffComparison, FitError> {
    let cutoff = fit_cutoff(sizes, smin)?;
    let power_law = fit_alpha(sizes, smin).ok_or(FitError::TooFewPoints {
        n: cutoff.n_tail,
        needed: MIN_WINDOW_POINTS,
        smin,
        smax: u64::MAX,
    })?;
    let ratio = (cutoff.log_likelihood - power_law.log_likelihood).max(0.0);
    let vs_power_law = NestedTest {
        ratio,
        p_value: 0.5 * erfc(ratio.sqrt()),
        p_value_uncorrected: erfc(ratio.sqrt()),
    };
    let smax = sizes.iter().copied().max().unwrap_or(smin);
    let truncated = fit_truncated(sizes, smin, smax)?;
    let law_cut = CutoffPowerLaw::new(cutoff.alpha, cutoff.lambda, smin).expect("a fitted law");
    let law_trunc = TruncatedPowerLaw::new(truncated.alpha, smin, smax).expect("a fitted law");
    let differences: Vec<f64> = sizes
        .iter()
        .filter(|&&s| s >= smin)
        .map(|&s| law_cut.log_pmf(s) - law_trunc.log_pmf(s))
        .collect();
    let vs_truncated = vuong_test(&differences);
    Ok(CutoffComparison {
        vs_truncated_verdict: Verdict::from_test(vs_truncated.ratio, vs_truncated.p_value),
        cutoff,
        power_law,
        vs_power_law,
        truncated,
        vs_truncated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::sampling::DiscretePowerLaw;
    use rand::RngExt;
    use rand_pcg::Pcg64;

    /// n exact draws of the cut-off law (α > 1): a discrete power law from smin accepted with probability e^{−λ(s − smin)}.
    fn cutoff_sample(alpha: f64, lambda: f64, smin: u64, n: usize, seed: u64) -> Vec<u64> {
        let law = DiscretePowerLaw::new(alpha, smin).expect("law");
        let mut rng = Pcg64::new(u128::from(seed), 0);
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let s = law.sample(&mut rng);
            if rng.random::<f64>() < (-lambda * (s - smin) as f64).exp() {
                out.push(s);
            }
        }
        out
    }

    // |z| < 3.5 per parameter: a correct, asymptotically normal MLE with the
    // Fisher errors it reports fails with probability 5·10⁻⁴ per parameter;
    // a wrong normalisation (the infinite power law's ζ, or a continuous
    // integral) shifts α̂ by many errors at these sample sizes.
    const Z_MAX: f64 = 3.5;

    #[test]
    fn recovers_alpha_and_lambda_across_regimes() {
        for &(alpha, lambda, smin, n, seed) in &[
            (1.5, 1e-3, 1, 10_000, 1),
            (2.2, 1e-4, 5, 20_000, 2),
            (1.2, 1e-2, 1, 10_000, 3),
            (1.8, 2e-5, 10, 20_000, 4),
        ] {
            let sizes = cutoff_sample(alpha, lambda, smin, n, seed);
            let fit = fit_cutoff(&sizes, smin).expect("fit");
            let za = (fit.alpha - alpha) / fit.alpha_stderr;
            let zl = (fit.lambda - lambda) / fit.lambda_stderr;
            eprintln!("α {alpha} λ {lambda}: {fit:?}, z {za:.2} {zl:.2}");
            assert!(!fit.lambda_at_zero && !fit.alpha_at_bound);
            assert!(za.abs() < Z_MAX && zl.abs() < Z_MAX, "{fit:?}");
            // The maximum of the exact likelihood: every neighbour is lower.
            let ell = |a: f64, l: f64| {
                let law = CutoffPowerLaw::new(a, l, smin).expect("law");
                sizes.iter().map(|&s| law.log_pmf(s)).sum::<f64>()
            };
            let top = ell(fit.alpha, fit.lambda);
            assert!((top - fit.log_likelihood).abs() < 1e-8 * top.abs());
            for (da, dl) in [(1e-3, 0.0), (-1e-3, 0.0), (0.0, 0.01), (0.0, -0.01)] {
                assert!(ell(fit.alpha + da, fit.lambda * (1.0 + dl)) < top);
            }
        }
    }

    #[test]
    fn lambda_on_the_boundary_for_a_steep_pure_power_law() {
        // α = 2.5 pure: the fitted λ is 0 in about half of the samples (the
        // boundary) and otherwise small; either way the nested test must not
        // reject the power law (p > 0.01 fails with probability ≤ 1 %).
        let sizes = crate::stats::csn_tests::power_law_sample(2.5, 1, 20_000, 7);
        let cmp = compare_cutoff(&sizes, 1).expect("fit");
        eprintln!("{:?} {:?}", cmp.cutoff, cmp.vs_power_law);
        assert!(cmp.vs_power_law.p_value > 0.01, "{:?}", cmp.vs_power_law);
        assert!(cmp.cutoff.lambda < 1e-3);
    }

    #[test]
    fn likelihood_ratios_tell_the_cutoff_shapes_apart() {
        // An exponential cut-off: the nested test rejects the pure power law
        // and Vuong prefers it to the hard truncation.
        let sizes = cutoff_sample(1.5, 1e-3, 1, 20_000, 11);
        let cmp = compare_cutoff(&sizes, 1).expect("fit");
        eprintln!(
            "cut-off data: {:?} {:?}",
            cmp.vs_power_law, cmp.vs_truncated
        );
        assert!(cmp.vs_power_law.p_value < 1e-6, "{:?}", cmp.vs_power_law);
        assert_eq!(cmp.vs_truncated_verdict, Verdict::PowerLaw, "{cmp:?}");
        // A hard truncation at 1000: Vuong prefers the truncated law.
        let law = TruncatedPowerLaw::new(1.5, 1, 1000).expect("law");
        let mut rng = Pcg64::new(12, 0);
        let hard: Vec<u64> = (0..20_000).map(|_| law.sample(&mut rng)).collect();
        let cmp = compare_cutoff(&hard, 1).expect("fit");
        eprintln!(
            "truncated data: {:?} {:?}",
            cmp.vs_power_law, cmp.vs_truncated
        );
        assert_eq!(cmp.vs_truncated_verdict, Verdict::Alternative, "{cmp:?}");
        assert!((cmp.truncated.alpha - 1.5).abs() < Z_MAX * cmp.truncated.alpha_stderr);
    }

    #[test]
    fn boundary_corrected_p_is_half_the_chi_square_one() {
        let sizes = cutoff_sample(2.0, 5e-4, 2, 5000, 5);
        let cmp = compare_cutoff(&sizes, 2).expect("fit");
        let t = cmp.vs_power_law;
        assert!((t.p_value - 0.5 * t.p_value_uncorrected).abs() <= 1e-15);
        // R from the two fits' own likelihoods.
        let r = cmp.cutoff.log_likelihood - cmp.power_law.log_likelihood;
        assert!(
            r >= -1e-9 * cmp.power_law.log_likelihood.abs(),
            "nested: R {r} < 0"
        );
        assert!((t.ratio - r.max(0.0)).abs() < 1e-9);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert!(matches!(
            fit_cutoff(&[1, 2, 3], 0),
            Err(FitError::InvalidWindow { .. })
        ));
        assert!(matches!(
            fit_cutoff(&[1, 2, 3], 1),
            Err(FitError::TooFewPoints { .. })
        ));
        assert!(matches!(
            fit_cutoff(&[7; 30], 1),
            Err(FitError::SingleValue { value: 7 })
        ));
    }
}
