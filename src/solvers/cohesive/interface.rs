//! The crack line y = 0: mode-I cohesive law and crack-fluid terms (PHYSICS.md
//! §4; paper §2 and §4, the cohesive model of ref. \[31\]).
//!
//! * Cohesive traction (effective: the solid's bond across the crack; the
//!   fluid pressure acts on the faces in addition), linear softening
//!   t = f_t (1 − w/w_c), w_c = 2 G_F / f_t, or exponential
//!   t = f_t exp(−f_t w / G_F); both dissipate ∫ t dw = G_F. Unloading
//!   follows the secant to the origin (damage-type) from the largest opening
//!   reached, w_max.
//! * Nodal (Newton–Cotes/Simpson-lumped) integration on each quadratic edge:
//!   weights (1, 4, 1)·h/6, the standard choice that avoids traction
//!   oscillations of Gauss-integrated interface elements.
//! * Below `w_floor` = 10⁻⁴ G_F/f_t (and for closing, w < 0) a stiff elastic
//!   penalty t = (f_t/w_floor) w; unloading along the secant to the origin.
//! * In the nonlinear iteration the law enters linearized with its
//!   consistent tangent, the negative softening slope scaled by θ ∈ [0, 1]
//!   ([`CohesiveLaw::traction_and_tangent`]; θ < 1 only when the full slope
//!   would make the iteration matrix lose its quasi-definite inertia;
//!   θ = 0 is [`CohesiveLaw::traction_and_stiffness`], non-negative).
//! * Face coupling F = ∫ N_u N_p ds (3 quadratic u-nodes × 2 linear p-nodes):
//!   the fluid pressure on the crack face in the momentum equation and the
//!   half-crack volume rate ∫ N_p u̇_y ds (= ẇ/2 in the half model) in the
//!   mass balance; it enters as Q̃ = Q + F, so the coupled system stays symmetric.
//! * Lubrication (cubic law): the half model carries half the channel flux,
//!   q/2 = −(w³/(24μ)) ∂p/∂x, H_c = ∫ (w³/(24μ)) ∂N_p/∂x ∂N_p/∂x ds.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use crate::kernel::ConfigError;

use serde::{Deserialize, Serialize};

use crate::numerics::quadrature::gauss_legendre;
use crate::numerics::shape::{line2, line3};

/// Mode-I traction–separation law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CohesiveLaw {
    /// t = f_t (1 − w/w_c) for w < w_c = 2 G_F/f_t, then 0.
    Linear {
        /// Tensile strength f_t (Pa).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Stress>")]
        tensile_strength: f64,
        /// Fracture energy G_F (J/m²).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::FractureEnergy>")]
        fracture_energy: f64,
    },
    /// t = f_t exp(−f_t w/G_F).
    Exponential {
        /// Tensile strength f_t (Pa).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Stress>")]
        tensile_strength: f64,
        /// Fracture energy G_F (J/m²).
        #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::FractureEnergy>")]
        fracture_energy: f64,
    },
}

impl CohesiveLaw {
    /// Tensile strength f_t.
    pub fn strength(&self) -> f64 {
        match *self {
            CohesiveLaw::Linear {
                tensile_strength, ..
            }
            | CohesiveLaw::Exponential {
                tensile_strength, ..
            } => tensile_strength,
        }
    }

    /// Fracture energy G_F.
    pub fn fracture_energy(&self) -> f64 {
        match *self {
            CohesiveLaw::Linear {
                fracture_energy, ..
            }
            | CohesiveLaw::Exponential {
                fracture_energy, ..
            } => fracture_energy,
        }
    }

    /// Opening beyond which the traction is zero (linear: w_c; exponential: 20 G_F/f_t, t < 2·10⁻⁹ f_t).
    pub fn critical_opening(&self) -> f64 {
        let (ft, gf) = (self.strength(), self.fracture_energy());
        match self {
            CohesiveLaw::Linear { .. } => 2.0 * gf / ft,
            CohesiveLaw::Exponential { .. } => 20.0 * gf / ft,
        }
    }

    /// Opening below which the secant is replaced by the penalty f_t / w_floor.
    pub fn w_floor(&self) -> f64 {
        1e-4 * self.fracture_energy() / self.strength()
    }

    /// Traction on the monotone envelope at opening w ≥ 0.
    pub fn envelope(&self, w: f64) -> f64 {
        let (ft, gf) = (self.strength(), self.fracture_energy());
        match self {
            CohesiveLaw::Linear { .. } => (ft * (1.0 - w / self.critical_opening())).max(0.0),
            CohesiveLaw::Exponential { .. } => {
                if w >= self.critical_opening() {
                    0.0
                } else {
                    ft * (-ft * w / gf).exp()
                }
            }
        }
    }

    /// Secant stiffness k_s with t = k_s w, given the largest opening reached so far.
    pub fn secant(&self, w: f64, w_max: f64) -> f64 {
        let wf = self.w_floor();
        let wref = w.max(w_max);
        if wref <= wf {
            return self.strength() / wf;
        }
        self.envelope(wref) / wref
    }

    /// Traction at opening w with history w_max (secant unloading, penalty below w_floor).
    pub fn traction(&self, w: f64, w_max: f64) -> f64 {
        self.secant(w, w_max) * w
    }

    /// Traction and the iteration stiffness k_t ≥ 0 at (w, w_max): the tangent
    /// on the penalty and unloading branches (w ≤ max(w_floor, w_max), and
    /// closing), 0 on the softening envelope (a modified Newton step that
    /// keeps the system quasi-definite; it converges while the softening
    /// slope is below the local elastic stiffness, i.e. without snap-back).
    pub fn traction_and_stiffness(&self, w: f64, w_max: f64) -> (f64, f64) {
        let wf = self.w_floor();
        if w <= 0.0 || w.max(w_max) <= wf {
            let k = self.strength() / wf;
            return (k * w, k);
        }
        if w < w_max {
            let k = self.secant(w, w_max);
            return (k * w, k);
        }
        (self.envelope(w), 0.0)
    }

    /// Slope dt/dw of the monotone envelope at w (≤ 0: the softening branch).
    pub fn envelope_slope(&self, w: f64) -> f64 {
        let (ft, gf) = (self.strength(), self.fracture_energy());
        if w >= self.critical_opening() {
            return 0.0;
        }
        match self {
            CohesiveLaw::Linear { .. } => -ft / self.critical_opening(),
            CohesiveLaw::Exponential { .. } => -ft * ft / gf * (-ft * w / gf).exp(),
        }
    }

    /// Traction and an iteration stiffness at (w, w_max): as
    /// [`Self::traction_and_stiffness`], but θ times the envelope's own
    /// (negative) slope on the softening branch (θ = 1: the consistent
    /// tangent, a Newton step; θ = 0: [`Self::traction_and_stiffness`]).
    pub fn traction_and_tangent(&self, w: f64, w_max: f64, theta: f64) -> (f64, f64) {
        let (t, k) = self.traction_and_stiffness(w, w_max);
        if k == 0.0 {
            (t, theta * self.envelope_slope(w))
        } else {
            (t, k)
        }
    }

    /// Check the values; `key` names the table.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        for (k, v) in [
            ("tensile_strength", self.strength()),
            ("fracture_energy", self.fracture_energy()),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::NotPositive {
                    key: format!("{key}.{k}"),
                    value: v,
                });
            }
        }
        Ok(())
    }
}

/// Simpson (nodal) integration weights of a quadratic edge of length h.
pub fn lumped_weights(h: f64) -> [f64; 3] {
    [h / 6.0, 4.0 * h / 6.0, h / 6.0]
}

/// Face coupling F\[a\]\[k\] = ∫ N³_a N²_k ds on an edge of length h (3-point Gauss: exact).
pub fn face_coupling(h: f64) -> [[f64; 2]; 3] {
    let (x, w) = gauss_legendre(3);
    let mut f = [[0.0; 2]; 3];
    for (s, ws) in x.iter().zip(&w) {
        let (n3, _) = line3(*s);
        let (n2, _) = line2(*s);
        for a in 0..3 {
            for k in 0..2 {
                f[a][k] += 0.5 * h * ws * n3[a] * n2[k];
            }
        }
    }
    f
}

/// Half-model lubrication matrix ∫ (w³/(24μ)) ∂N²_a/∂x ∂N²_b/∂x ds on an edge of
/// length h with nodal openings `w` (quadratic; negative openings count as 0; 4-point Gauss: exact for w³).
pub fn lubrication(h: f64, w: [f64; 3], viscosity: f64) -> [[f64; 2]; 2] {
    cubic_law(h, w, 24.0 * viscosity)
}

/// Cubic-law lubrication matrix ∫ (w³/d) ∂N²_a/∂s ∂N²_b/∂s ds on an edge of
/// length h with nodal openings `w` and denominator d (24μ: the half model's
/// half channel; 12μ: the full channel); negative openings count as 0;
/// 4-point Gauss, exact for the quadratic w's cube.
pub fn cubic_law(h: f64, w: [f64; 3], denominator: f64) -> [[f64; 2]; 2] {
    let (x, wt) = gauss_legendre(4);
    let mut int = 0.0;
    for (s, ws) in x.iter().zip(&wt) {
        let (n3, _) = line3(*s);
        let wq: f64 = (0..3).map(|a| n3[a] * w[a]).sum::<f64>().max(0.0);
        int += 0.5 * h * ws * wq.powi(3);
    }
    let c = int / (denominator * h * h);
    [[c, -c], [-c, c]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One interface element driven by prescribed opening: its traction
    /// follows the law (f_t at the onset, zero at w_c) and ∫ t dw over the
    /// full separation equals G_F. The penalty branch below
    /// w_floor = 10⁻⁴ G_F/f_t stores ½ f_t w_floor instead of ≈ f_t w_floor,
    /// so ∫ t dw = (1 − 5·10⁻⁵) G_F; the exponential law is truncated at
    /// 20 G_F/f_t (e⁻²⁰); the trapezoidal sum on 2·10⁵ steps adds < 10⁻⁶.
    /// Measured: linear 5.01·10⁻⁵, exponential 5.25·10⁻⁵. Tolerance 10⁻⁴.
    #[test]
    fn traction_separation_and_dissipated_energy() {
        for law in [
            CohesiveLaw::Linear {
                tensile_strength: 2e6,
                fracture_energy: 100.0,
            },
            CohesiveLaw::Exponential {
                tensile_strength: 2e6,
                fracture_energy: 100.0,
            },
        ] {
            law.validate("cohesive").unwrap();
            let wc = law.critical_opening();
            let ft = law.strength();
            // Onset: traction at w_floor is f_t (to the envelope's slope).
            let t0 = law.traction(law.w_floor(), 0.0);
            assert!((t0 - ft).abs() < 2e-3 * ft, "{law:?}: {t0}");
            // Energy of a single node of unit tributary length: ∫ t dw.
            let n = 200_000;
            let mut energy = 0.0;
            let mut w_max: f64 = 0.0;
            let mut prev = (0.0, 0.0);
            for k in 1..=n {
                let w = 1.05 * wc * k as f64 / n as f64;
                let t = law.traction(w, w_max);
                w_max = w_max.max(w);
                energy += 0.5 * (t + prev.1) * (w - prev.0);
                prev = (w, t);
            }
            let gf = law.fracture_energy();
            let rel = (energy - gf).abs() / gf;
            assert!(
                rel < 1e-4,
                "{law:?}: ∫t dw = {energy} vs G_F = {gf} ({rel:e})"
            );
            assert_eq!(law.traction(1.01 * wc, w_max), 0.0);
            // Unloading goes back along the secant, reloading returns to the envelope.
            let w1 = 0.3 * wc;
            let t_env = law.envelope(w1);
            assert!((law.traction(0.5 * w1, w1) - 0.5 * t_env).abs() < 1e-9 * ft);
            assert!((law.traction(w1, w1) - t_env).abs() < 1e-9 * ft);
        }
        let half = CohesiveLaw::Linear {
            tensile_strength: 1.0,
            fracture_energy: 1.0,
        };
        assert!((half.envelope(1.0) - 0.5).abs() < 1e-15, "t(w_c/2) = f_t/2");
        let bad = CohesiveLaw::Linear {
            tensile_strength: -1.0,
            fracture_energy: 1.0,
        };
        assert!(
            bad.validate("c")
                .unwrap_err()
                .to_string()
                .contains("c.tensile_strength")
        );
    }

    /// The softening tangent is the envelope's derivative (central difference,
    /// 10⁻⁶ relative: the linear law is exact, the exponential's second-order
    /// difference error is (f_t δ/G_F)²/6 ≈ 10⁻¹²), zero beyond w_c, and
    /// θ = 0 gives back the non-negative iteration stiffness.
    #[test]
    fn softening_tangent_is_the_envelope_slope() {
        for law in [
            CohesiveLaw::Linear {
                tensile_strength: 2e6,
                fracture_energy: 100.0,
            },
            CohesiveLaw::Exponential {
                tensile_strength: 2e6,
                fracture_energy: 100.0,
            },
        ] {
            let wc = law.critical_opening();
            for w in [0.1 * wc, 0.4 * wc, 0.8 * wc] {
                let d = 1e-6 * wc;
                let fd = (law.envelope(w + d) - law.envelope(w - d)) / (2.0 * d);
                let (t, k) = law.traction_and_tangent(w, w, 1.0);
                assert_eq!(t, law.envelope(w));
                assert!(
                    k < 0.0 && ((k - fd) / fd).abs() < 1e-6,
                    "{law:?} at {w}: {k} vs {fd}"
                );
                let (t0, k0) = law.traction_and_tangent(w, w, 0.0);
                assert_eq!((t0, k0), law.traction_and_stiffness(w, w));
                assert_eq!(law.traction_and_tangent(w, w, 0.5).1, 0.5 * k);
            }
            assert_eq!(law.envelope_slope(1.01 * wc), 0.0);
            // Penalty and unloading branches keep their positive stiffness.
            let wf = law.w_floor();
            assert_eq!(
                law.traction_and_tangent(0.5 * wf, 0.0, 1.0).1,
                law.strength() / wf
            );
            let (_, ku) = law.traction_and_tangent(0.2 * wc, 0.4 * wc, 1.0);
            assert_eq!(ku, law.secant(0.2 * wc, 0.4 * wc));
        }
    }

    /// F sums to ∫ N³_a ds = (1, 4, 1) h/6; the lubrication matrix of a uniform
    /// opening is (w³/(24 μ h)) [1 −1; −1 1].
    #[test]
    fn face_matrices() {
        let h = 0.4;
        let f = face_coupling(h);
        for (a, want) in lumped_weights(h).iter().enumerate() {
            assert!((f[a][0] + f[a][1] - want).abs() < 1e-15);
        }
        let l = lubrication(h, [1e-3; 3], 1e-3);
        let want = 1e-9 / (24.0 * 1e-3 * h);
        assert!((l[0][0] - want).abs() < 1e-12 * want && (l[0][1] + want).abs() < 1e-12 * want);
    }
}
