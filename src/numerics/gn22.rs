//! The GN22 time integrator (Generalized Newmark, p = 2) in Zienkiewicz's
//! form, as used by Peruzzo et al., for the semi-discrete system
//!
//! ```text
//!     M ä + C ȧ + K a = f .
//! ```
//!
//! One step from the state (aₙ, ȧₙ, äₙ) to (a_{n+1}, ȧ_{n+1}, ä_{n+1}) reads
//!
//! ```text
//! (G1)  A = 2/(β₂Δt²) M + 2β₁/(β₂Δt) C + K  =  c_M M + c_C C + K
//!
//! (G2)  ȧ̂ = −2β₁/(β₂Δt) aₙ + (1 − 2β₁/β₂) ȧₙ + (1 − β₁/β₂) Δt äₙ
//!       ä̂ = −2/(β₂Δt²) aₙ − 2/(β₂Δt) ȧₙ − (1 − β₂)/β₂ äₙ
//!
//! (G3)  a_{n+1} = A⁻¹ (f_{n+1} − C ȧ̂ − M ä̂)
//!
//!       ä_{n+1} = ä̂ + 2/(β₂Δt²) a_{n+1}       (correctors)
//!       ȧ_{n+1} = ȧ̂ + 2β₁/(β₂Δt) a_{n+1}
//! ```
//!
//! The paper prints (G3) as a_{n+1} = −A⁻¹(f_{n+1} + C ȧ̂ + M ä̂); that is a
//! sign typo: inserting the correctors into the equation of motion at
//! t_{n+1},
//!
//! ```text
//!     M (ä̂ + c_M a_{n+1}) + C (ȧ̂ + c_C a_{n+1}) + K a_{n+1} = f_{n+1},
//! ```
//!
//! gives A a_{n+1} = f_{n+1} − C ȧ̂ − M ä̂, which is what is implemented.
//!
//! # Equivalence with the Newmark relations
//!
//! The correctors are the classical Newmark relations
//!
//! ```text
//!     a_{n+1} = aₙ + Δt ȧₙ + ½Δt² [(1 − β₂) äₙ + β₂ ä_{n+1}]
//!     ȧ_{n+1} = ȧₙ + Δt [(1 − β₁) äₙ + β₁ ä_{n+1}]
//! ```
//!
//! solved for the new rates. Solving the first for ä_{n+1}:
//!
//! ```text
//!     ä_{n+1} = 2/(β₂Δt²) (a_{n+1} − aₙ − Δt ȧₙ) − (1 − β₂)/β₂ äₙ
//!             = ä̂ + 2/(β₂Δt²) a_{n+1} .
//! ```
//!
//! Inserting this into the second:
//!
//! ```text
//!     ȧ_{n+1} = ȧₙ + Δt (1 − β₁) äₙ + β₁Δt ä̂ + 2β₁/(β₂Δt) a_{n+1}
//!             = −2β₁/(β₂Δt) aₙ + (1 − 2β₁/β₂) ȧₙ
//!               + Δt [(1 − β₁) − β₁(1 − β₂)/β₂] äₙ + 2β₁/(β₂Δt) a_{n+1},
//! ```
//!
//! and (1 − β₁) − β₁(1 − β₂)/β₂ = 1 − β₁/β₂, so ȧ_{n+1} = ȧ̂ + 2β₁/(β₂Δt) a_{n+1}.
//! (In the classical notation β₁ = γ and β₂ = 2β.)
//!
//! # Stability and dissipation
//!
//! The scheme is unconditionally stable for β₂ ≥ β₁ ≥ ½. β₁ = ½ is
//! second-order accurate and non-dissipative (β₁ = β₂ = ½ is the trapezoidal
//! rule); β₁ > ½ adds numerical damping of the high frequencies at the price
//! of first-order accuracy, and β₂ = (β₁ + ½)²/2 gives the optimal
//! high-frequency dissipation for a given β₁. The defaults are β₁ = 0.6,
//! β₂ = 0.605.
//!
//! # Use
//!
//! The caller owns M, C, K (typically sparse) and the linear solver, so this
//! module only works on vectors: per step, call [`Gn22::predict`], form the
//! right-hand side f_{n+1} − C ȧ̂ − M ä̂ and solve with A (G1), then call
//! [`Gn22::correct`].

use serde::{Deserialize, Serialize};

/// Default β₁ (mildly dissipative).
pub const DEFAULT_BETA1: f64 = 0.6;
/// Default β₂ = (β₁ + ½)²/2, optimal dissipation for the default β₁.
pub const DEFAULT_BETA2: f64 = 0.605;

/// Parameters of the GN22 integrator: β₁, β₂ and the time step Δt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gn22 {
    /// β₁ (Newmark's γ), weight of ä_{n+1} in the velocity update.
    pub beta1: f64,
    /// β₂ (Newmark's 2β), weight of ä_{n+1} in the displacement update.
    pub beta2: f64,
    /// Time step Δt.
    pub dt: f64,
}

/// GN22 parameters outside the unconditional-stability bounds β₂ ≥ β₁ ≥ ½, Δt > 0.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Gn22Error {
    /// A parameter that is NaN or infinite.
    #[error("GN22 parameters must be finite: β₁ = {beta1}, β₂ = {beta2}, Δt = {dt}")]
    NonFinite {
        /// β₁.
        beta1: f64,
        /// β₂.
        beta2: f64,
        /// Δt.
        dt: f64,
    },
    /// Δt ≤ 0.
    #[error("GN22 time step must be positive: Δt = {0}")]
    TimeStep(f64),
    /// β₁ < ½ or β₂ < β₁.
    #[error(
        "GN22 requires {rule} (unconditional-stability bounds β₂ ≥ β₁ ≥ ½): β₁ = {beta1}, β₂ = {beta2}"
    )]
    Unstable {
        /// The bound violated.
        rule: &'static str,
        /// β₁.
        beta1: f64,
        /// β₂.
        beta2: f64,
    },
}

impl Gn22 {
    /// Checked constructor: all finite, Δt > 0 and β₂ ≥ β₁ ≥ ½.
    pub fn new(beta1: f64, beta2: f64, dt: f64) -> Result<Self, Gn22Error> {
        let g = Self { beta1, beta2, dt };
        g.validate()?;
        Ok(g)
    }

    /// Checks the parameters (e.g. after deserialization), as [`Gn22::new`] does.
    pub fn validate(&self) -> Result<(), Gn22Error> {
        let Self { beta1, beta2, dt } = *self;
        if !(beta1.is_finite() && beta2.is_finite() && dt.is_finite()) {
            return Err(Gn22Error::NonFinite { beta1, beta2, dt });
        }
        if dt <= 0.0 {
            return Err(Gn22Error::TimeStep(dt));
        }
        if beta1 < 0.5 {
            return Err(Gn22Error::Unstable {
                rule: "β₁ ≥ ½",
                beta1,
                beta2,
            });
        }
        if beta2 < beta1 {
            return Err(Gn22Error::Unstable {
                rule: "β₂ ≥ β₁",
                beta1,
                beta2,
            });
        }
        Ok(())
    }

    /// c_M = 2/(β₂Δt²), the factor of M in the iteration matrix A (G1).
    pub fn mass_coefficient(&self) -> f64 {
        2.0 / (self.beta2 * self.dt * self.dt)
    }

    /// c_C = 2β₁/(β₂Δt), the factor of C in the iteration matrix A (G1).
    pub fn damping_coefficient(&self) -> f64 {
        2.0 * self.beta1 / (self.beta2 * self.dt)
    }

    /// (G2): the predictors (ȧ̂, ä̂) from (aₙ, ȧₙ, äₙ), written into the output slices.
    ///
    /// # Panics
    /// If the five slices do not all have the same length.
    pub fn predict(
        &self,
        a: &[f64],
        v: &[f64],
        acc: &[f64],
        v_hat: &mut [f64],
        acc_hat: &mut [f64],
    ) {
        let n = a.len();
        assert!(
            v.len() == n && acc.len() == n && v_hat.len() == n && acc_hat.len() == n,
            "GN22 predict: slice lengths differ"
        );
        let (b1, b2, dt) = (self.beta1, self.beta2, self.dt);
        let c_m = self.mass_coefficient();
        let c_c = self.damping_coefficient();
        // (G2) velocity predictor coefficients.
        let v_from_v = 1.0 - 2.0 * b1 / b2;
        let v_from_acc = (1.0 - b1 / b2) * dt;
        // (G2) acceleration predictor coefficients.
        let acc_from_v = 2.0 / (b2 * dt);
        let acc_from_acc = (1.0 - b2) / b2;
        for i in 0..n {
            v_hat[i] = -c_c * a[i] + v_from_v * v[i] + v_from_acc * acc[i];
            acc_hat[i] = -c_m * a[i] - acc_from_v * v[i] - acc_from_acc * acc[i];
        }
    }

    /// Correctors: (ȧ_{n+1}, ä_{n+1}) from a_{n+1} and the predictors.
    ///
    /// ȧ_{n+1} = ȧ̂ + c_C a_{n+1} and ä_{n+1} = ä̂ + c_M a_{n+1}.
    ///
    /// # Panics
    /// If the five slices do not all have the same length.
    pub fn correct(
        &self,
        a_new: &[f64],
        v_hat: &[f64],
        acc_hat: &[f64],
        v_new: &mut [f64],
        acc_new: &mut [f64],
    ) {
        let n = a_new.len();
        assert!(
            v_hat.len() == n && acc_hat.len() == n && v_new.len() == n && acc_new.len() == n,
            "GN22 correct: slice lengths differ"
        );
        let c_m = self.mass_coefficient();
        let c_c = self.damping_coefficient();
        for i in 0..n {
            v_new[i] = v_hat[i] + c_c * a_new[i];
            acc_new[i] = acc_hat[i] + c_m * a_new[i];
        }
    }
}

/// A state (a, ȧ, ä) of a GN22 integration.
#[derive(Debug, Clone, PartialEq)]
pub struct Gn22State {
    /// Primary unknowns a.
    pub a: Vec<f64>,
    /// First time derivative ȧ.
    pub v: Vec<f64>,
    /// Second time derivative ä.
    pub acc: Vec<f64>,
}

impl Gn22State {
    /// The state at rest, a = ȧ = ä = 0, with `n` unknowns.
    pub fn zeros(n: usize) -> Self {
        Self {
            a: vec![0.0; n],
            v: vec![0.0; n],
            acc: vec![0.0; n],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    use crate::numerics::testing::Rng;

    /// One GN22 step of the scalar equation m ü + c u̇ + k u = f, through the
    /// public vector API, exactly as the lattice does it with matrices.
    fn sdof_step(g: &Gn22, m: f64, c: f64, k: f64, f: f64, s: &mut Gn22State) {
        let (mut v_hat, mut acc_hat) = ([0.0], [0.0]);
        g.predict(&s.a, &s.v, &s.acc, &mut v_hat, &mut acc_hat);
        // (G1) and (G3).
        let a_mat = g.mass_coefficient() * m + g.damping_coefficient() * c + k;
        let a_new = [(f - c * v_hat[0] - m * acc_hat[0]) / a_mat];
        g.correct(&a_new, &v_hat, &acc_hat, &mut s.v, &mut s.acc);
        s.a = a_new.to_vec();
    }

    fn sdof_start(m: f64, c: f64, k: f64, u0: f64, v0: f64) -> Gn22State {
        Gn22State {
            a: vec![u0],
            v: vec![v0],
            acc: vec![-(c * v0 + k * u0) / m],
        }
    }

    #[test]
    fn trapezoidal_rule_reproduces_the_exact_discrete_solution() {
        // With β₁ = β₂ = ½ the amplification matrix of ü + ω²u = 0 has the
        // eigenvalues e^{±iθ}, θ = 2 atan(ωΔt/2), and u₀ = 1, u̇₀ = 0 gives
        // u₁ = (1 − s²)/(1 + s²) = cos θ (s = ωΔt/2): hence uₙ = cos(nθ)
        // exactly, and the only discrepancy is round-off.
        let (m, k) = (1.0, (2.0 * PI).powi(2));
        let omega = (k / m).sqrt();
        let g = Gn22::new(0.5, 0.5, 0.05).unwrap();
        let theta = 2.0 * (omega * g.dt / 2.0).atan();
        let mut s = sdof_start(m, 0.0, k, 1.0, 0.0);
        let mut worst = 0.0_f64;
        for n in 1..=400 {
            sdof_step(&g, m, 0.0, k, 0.0, &mut s);
            let exact = (n as f64 * theta).cos();
            worst = worst.max((s.a[0] - exact).abs());
            assert!(
                (s.a[0] - exact).abs() < 1e-12,
                "n = {n}: {} vs {exact}",
                s.a[0]
            );
        }
        eprintln!("trapezoidal: max |uₙ − cos(nθ)| over n ≤ 400 = {worst:e}");
    }

    /// The algorithmic energy E* = ½mu̇² + ½ku² + ¼(β₂ − β₁)Δt² m ü² of an
    /// undamped SDOF. Writing [[x]] = x_{n+1} − xₙ, the Newmark relations give
    /// the exact identity
    ///
    /// ```text
    ///     [[E*]] = −(β₁ − ½) [ k [[u]]² + ½(β₂ − β₁) Δt² m [[ü]]² ] ≤ 0 ,
    /// ```
    ///
    /// so E* never increases for β₂ ≥ β₁ ≥ ½ (and is conserved for β₁ = ½,
    /// β₂ = β₁). The plain energy ½mu̇² + ½ku² is not monotone step to step for
    /// β₂ > β₁: it oscillates by O((β₂ − β₁)(ωΔt)²) around the decaying E*
    /// (e.g. it rises by ~1e-7 relative at step 201 for ωΔt = 0.3 with the
    /// default β's), so it is only checked to stay below E*₀.
    fn algorithmic_energy(g: &Gn22, m: f64, k: f64, s: &Gn22State) -> f64 {
        let (u, v, acc) = (s.a[0], s.v[0], s.acc[0]);
        0.5 * m * v * v + 0.5 * k * u * u + 0.25 * (g.beta2 - g.beta1) * g.dt * g.dt * m * acc * acc
    }

    #[test]
    fn dissipative_parameters_decay_the_algorithmic_energy_monotonically() {
        let (m, k) = (1.0, (2.0 * PI).powi(2));
        let omega = (k / m).sqrt();
        // The brief's case Δt = 0.05 (ωΔt ≈ 0.31) and a sweep up to ωΔt = 100.
        for omega_dt in [0.05 * omega, 0.01, 0.3, 1.0, 3.0, 10.0, 100.0] {
            let g = Gn22::new(DEFAULT_BETA1, DEFAULT_BETA2, omega_dt / omega).unwrap();
            let plain = |s: &Gn22State| 0.5 * m * s.v[0] * s.v[0] + 0.5 * k * s.a[0] * s.a[0];
            let mut s = sdof_start(m, 0.0, k, 1.0, 0.0);
            let e0 = algorithmic_energy(&g, m, k, &s);
            let mut e_prev = e0;
            for n in 1..=400 {
                let old = s.clone();
                sdof_step(&g, m, 0.0, k, 0.0, &mut s);
                let e = algorithmic_energy(&g, m, k, &s);
                // Monotone decay, to round-off relative to E*₀.
                assert!(
                    e <= e_prev + 1e-12 * e0,
                    "ωΔt = {omega_dt}, n = {n}: E* rose {e_prev} → {e}"
                );
                // The exact dissipation identity above.
                let (du, dacc) = (s.a[0] - old.a[0], s.acc[0] - old.acc[0]);
                let loss = (g.beta1 - 0.5)
                    * (k * du * du + 0.5 * (g.beta2 - g.beta1) * g.dt * g.dt * m * dacc * dacc);
                assert!(
                    (e - e_prev + loss).abs() <= 1e-12 * e0,
                    "ωΔt = {omega_dt}, n = {n}: [[E*]] = {} vs −{loss}",
                    e - e_prev
                );
                assert!(plain(&s) <= e0 * (1.0 + 1e-12), "ωΔt = {omega_dt}, n = {n}");
                e_prev = e;
            }
            assert!(e_prev < e0, "ωΔt = {omega_dt}: no numerical damping");
            eprintln!(
                "GN22(0.6, 0.605), ωΔt = {omega_dt}: E*₄₀₀/E*₀ = {:e}",
                e_prev / e0
            );
        }
    }

    #[test]
    fn dissipative_parameters_keep_the_amplitude_below_one() {
        // The brief's case: Δt = 0.05, u₀ = 1, u̇₀ = 0, default β's.
        let (m, k) = (1.0, (2.0 * PI).powi(2));
        let g = Gn22::new(DEFAULT_BETA1, DEFAULT_BETA2, 0.05).unwrap();
        let mut s = sdof_start(m, 0.0, k, 1.0, 0.0);
        let mut peak_first = 0.0_f64;
        let mut peak_last = 0.0_f64;
        for n in 1..=400 {
            sdof_step(&g, m, 0.0, k, 0.0, &mut s);
            assert!(s.a[0].abs() <= 1.0, "n = {n}: |u| = {} > 1", s.a[0]);
            // The period is 1 = 20 steps: compare the first and last periods.
            if n <= 20 {
                peak_first = peak_first.max(s.a[0].abs());
            }
            if n > 380 {
                peak_last = peak_last.max(s.a[0].abs());
            }
        }
        eprintln!(
            "GN22(0.6, 0.605), Δt = 0.05: peak |u| first period {peak_first}, last {peak_last}"
        );
        assert!(peak_last < peak_first);
    }

    /// Exact solution of ü + 2ζω u̇ + ω² u = 0, u(0) = 1, u̇(0) = 0 (ζ < 1).
    fn damped_exact(zeta: f64, omega: f64, t: f64) -> f64 {
        let omega_d = omega * (1.0 - zeta * zeta).sqrt();
        (-zeta * omega * t).exp()
            * ((omega_d * t).cos() + zeta * omega / omega_d * (omega_d * t).sin())
    }

    fn damped_error_at_one(dt: f64, zeta: f64, omega: f64) -> f64 {
        let (m, c, k) = (1.0, 2.0 * zeta * omega, omega * omega);
        let g = Gn22::new(0.5, 0.5, dt).unwrap();
        let steps = (1.0 / dt).round() as usize;
        let mut s = sdof_start(m, c, k, 1.0, 0.0);
        for _ in 0..steps {
            sdof_step(&g, m, c, k, 0.0, &mut s);
        }
        (s.a[0] - damped_exact(zeta, omega, 1.0)).abs()
    }

    #[test]
    fn damped_oscillator_converges_at_second_order() {
        // For linear problems β₁ = β₂ = ½ is the trapezoidal rule on (u, u̇),
        // whose per-step factor for a mode e^{λt} is
        // (1 + λΔt/2)/(1 − λΔt/2) = exp(λΔt + (λΔt)³/12 + O(Δt⁵)). Here
        // λ = −ζω ± iω_d, |λ| = ω, so after time t each mode's exponent is off
        // by ≈ ωt(ωΔt)²/12, and u = Σ c± e^{λ±t} with |c±| = ½/√(1 − ζ²)
        // gives the leading-order bound
        //     |u − u_exact| ≤ e^{−ζωt}/√(1 − ζ²) · ωt(ωΔt)²/12 .
        // We allow 10 % above it for the O(Δt⁴) terms, and check the error
        // ratio for Δt → Δt/2. ω = 5 puts t = 1 away from an extremum of u,
        // where the phase error would be invisible.
        let (zeta, omega, t) = (0.1, 5.0, 1.0);
        for dt in [0.02, 0.01, 0.005] {
            let err = damped_error_at_one(dt, zeta, omega);
            let bound = (-zeta * omega * t).exp() / (1.0 - zeta * zeta).sqrt()
                * omega
                * t
                * (omega * dt).powi(2)
                / 12.0;
            eprintln!(
                "damped: Δt = {dt}: |u − u_exact|(t=1) = {err:e}, bound {bound:e}, ratio {}",
                err / bound
            );
            assert!(err < 1.1 * bound, "Δt = {dt}: error {err} vs bound {bound}");
        }
        let ratio =
            damped_error_at_one(0.01, zeta, omega) / damped_error_at_one(0.005, zeta, omega);
        eprintln!("damped: error ratio Δt = 0.01 / 0.005 = {ratio}");
        assert!((3.9..4.1).contains(&ratio), "order ratio {ratio} not ≈ 4");
    }

    #[test]
    fn correctors_satisfy_the_newmark_relations() {
        let mut rng = Rng::new(7);
        for _ in 0..100 {
            let beta1 = rng.uniform(0.5, 1.0);
            let beta2 = rng.uniform(beta1, 1.5);
            let dt = rng.uniform(0.01, 1.0);
            let g = Gn22::new(beta1, beta2, dt).unwrap();
            let n = 5;
            let mut draw = || (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect::<Vec<_>>();
            let (a, v, acc, a_new) = (draw(), draw(), draw(), draw());
            let (mut v_hat, mut acc_hat) = (vec![0.0; n], vec![0.0; n]);
            let (mut v_new, mut acc_new) = (vec![0.0; n], vec![0.0; n]);
            g.predict(&a, &v, &acc, &mut v_hat, &mut acc_hat);
            g.correct(&a_new, &v_hat, &acc_hat, &mut v_new, &mut acc_new);
            for i in 0..n {
                // Newmark displacement and velocity relations, checked as
                // residuals scaled by the size of their terms.
                let a_nm = a[i]
                    + dt * v[i]
                    + 0.5 * dt * dt * ((1.0 - beta2) * acc[i] + beta2 * acc_new[i]);
                let v_nm = v[i] + dt * ((1.0 - beta1) * acc[i] + beta1 * acc_new[i]);
                let scale_a = 1.0 + a[i].abs() + dt * v[i].abs();
                let scale_v = 1.0 + v[i].abs() + dt * acc[i].abs();
                assert!(
                    (a_nm - a_new[i]).abs() < 1e-12 * scale_a,
                    "{a_nm} vs {}",
                    a_new[i]
                );
                assert!(
                    (v_nm - v_new[i]).abs() < 1e-12 * scale_v,
                    "{v_nm} vs {}",
                    v_new[i]
                );
            }
        }
    }

    #[test]
    fn new_rejects_parameters_outside_the_stability_bounds() {
        assert!(Gn22::new(0.5, 0.5, 0.1).is_ok());
        assert!(Gn22::new(DEFAULT_BETA1, DEFAULT_BETA2, 1e-3).is_ok());
        let e = Gn22::new(0.49, 0.6, 0.1).unwrap_err().to_string();
        assert!(e.contains("β₁ ≥ ½") && e.contains("0.49"), "{e}");
        let e = Gn22::new(0.6, 0.55, 0.1).unwrap_err().to_string();
        assert!(e.contains("β₂ ≥ β₁") && e.contains("0.55"), "{e}");
        assert!(Gn22::new(0.6, 0.605, 0.0).is_err());
        assert!(Gn22::new(0.6, 0.605, -0.1).is_err());
        assert!(Gn22::new(f64::NAN, 0.605, 0.1).is_err());
        assert!(Gn22::new(0.6, f64::NAN, 0.1).is_err());
        assert!(Gn22::new(0.6, 0.605, f64::NAN).is_err());
        assert!(Gn22::new(0.6, f64::INFINITY, 0.1).is_err());
    }

    #[test]
    fn default_beta2_is_the_optimal_dissipation_value() {
        assert!((DEFAULT_BETA2 - (DEFAULT_BETA1 + 0.5).powi(2) / 2.0).abs() < 1e-15);
    }

    #[test]
    fn coefficients_match_g1() {
        let g = Gn22::new(0.6, 0.605, 0.05).unwrap();
        assert!((g.mass_coefficient() - 2.0 / (0.605 * 0.0025)).abs() < 1e-9);
        assert!((g.damping_coefficient() - 2.0 * 0.6 / (0.605 * 0.05)).abs() < 1e-12);
    }
}
