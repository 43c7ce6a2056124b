//! The tip rule: where the crack goes and whether it goes, the same on any mesh.
//!
//! The paper (§4, after Secchi & Schrefler) advances the tip by Δs normal
//! to the maximum principal stress once the Rankine criterion σ₁ > f_t
//! holds. At a crack tip the stress is singular (∝ r^{−1/2}), so "the
//! stress at the tip" has to be read at a length scale, or the rule depends
//! on the element size. The rule here reads it on a ring of radius r_c
//! around the tip (PHYSICS.md §4, "Curved paths"):
//!
//! 1. sample the stress on the ring, θ measured from the crack's direction
//!    (the recovered, continuous P2 stress, [`Elastic::recovered_stress`]),
//!    and smooth it by a least-squares fit of each component in
//!    1, cos(kθ/2), sin(kθ/2), k ≤ 7. These contain the angular functions
//!    of the near-tip (Williams) terms that matter: the singular r^{−1/2}
//!    terms (harmonics ½, 3⁄2, 5⁄2 in the Cartesian components) and the
//!    T-stress (harmonic 0), with room for the next terms. So the fit keeps
//!    the near-tip field and removes the element-to-element noise of the
//!    discrete stress (a maximum of σ_θθ is flat: a 1 % noise moves it by
//!    degrees, measured ±2° for mode I at r_c = 8 h_tip without the fit);
//!    take the maximum θ* of the fitted hoop stress
//!    σ_θθ(θ) = e_θᵀ σ e_θ (a 0.1° scan and a parabola);
//! 2. at θ* the shear σ_rθ vanishes (for the near-tip field
//!    ∂σ_θθ/∂θ = −(3/2) σ_rθ), so σ_θθ is the principal stress σ₁ there and
//!    the radial direction is normal to σ₁: advancing normal to σ₁ *at the
//!    point of the ring where σ₁ is hoop and largest* is the maximum
//!    tangential stress criterion of Erdogan & Sih. The advance direction is
//!    computed as the paper states it: normal to σ₁ at θ* (the sign pointing
//!    away from the tip);
//! 3. Rankine: the tip advances when σ₁(θ*) > f_t.
//!
//! A disc average of the stress tensor, the other reading of "the stress
//! at the tip", is not used: its σ₁ normal gives θ = −½ arctan(4 K_II/K_I),
//! which agrees with Erdogan & Sih to first order in K_II/K_I only (−41°
//! instead of −60° at β = 30°; derived from the angular means of Williams'
//! singular terms, 3.2, 4.8 and 3.2 for σ_xx, σ_yy, σ_xy).
//!
//! The length scale: with a T-stress the hoop maximum drifts from the
//! singular-field angle by O(√(r_c/a)) (a: crack length), and on the ring
//! the mesh must resolve the field (h ≤ r_c/2 there, checked:
//! [`TipError::CoarseRing`]). r_c is a length of the model, like Δs; the
//! Rankine check at r_c is a point-stress criterion with the toughness
//! K_IC = f_t √(2π r_c) for a mode-I crack.

use std::f64::consts::PI;

use faer::Mat;
use faer::prelude::SolveLstsq;

use super::elastic::{Elastic, interpolate};
use crate::numerics::tri::mesh::{Tip, TriMesh};
use crate::solvers::cohesive::continuum::principal;

/// The tip rule's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipRule {
    /// Ring radius r_c.
    pub ring_radius: f64,
    /// Number of samples on the ring.
    pub samples: usize,
    /// Tensile strength f_t (Rankine).
    pub tensile_strength: f64,
}

/// The tip's state under the rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipStress {
    /// The largest hoop stress on the ring.
    pub hoop_max: f64,
    /// Its angle θ* from the crack's direction (radians, counter-clockwise).
    pub hoop_angle: f64,
    /// The largest principal stress σ₁ at θ*.
    pub sigma1: f64,
    /// Unit vector normal to σ₁ at θ*, away from the tip: the advance direction.
    pub advance: [f64; 2],
    /// The advance direction's angle from the crack's direction (radians):
    /// the kink angle.
    pub kink: f64,
    /// Rankine: σ₁(θ*) > f_t.
    pub exceeds: bool,
}

/// Why the rule cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TipError {
    /// A ring point outside the mesh (the ring crosses the boundary).
    #[error("the ring of radius {radius} around the tip leaves the mesh at ({x}, {y})")]
    Outside {
        /// The ring radius.
        radius: f64,
        /// The point's x.
        x: f64,
        /// The point's y.
        y: f64,
    },
    /// Elements on the ring too large to resolve the field there.
    #[error("elements of size {h} on the tip ring of radius {radius} (need h ≤ radius/2)")]
    CoarseRing {
        /// The largest element size on the ring.
        h: f64,
        /// The ring radius.
        radius: f64,
    },
}

/// Highest half-angle harmonic k of the ring fit (cos(kθ/2), sin(kθ/2)).
pub const HIGHEST_HARMONIC: usize = 7;

/// Number of functions of the ring fit: 1 and cos(kθ/2), sin(kθ/2) for k = 1..=7.
const HARMONIC_BASIS: usize = 2 * HIGHEST_HARMONIC + 1;

/// The ring fit's functions at θ.
fn harmonics(theta: f64) -> [f64; HARMONIC_BASIS] {
    let mut h = [0.0; HARMONIC_BASIS];
    h[0] = 1.0;
    for k in 1..=HIGHEST_HARMONIC {
        let arg = 0.5 * k as f64 * theta;
        h[2 * k - 1] = arg.cos();
        h[2 * k] = arg.sin();
    }
    h
}

/// The elements whose bounding box meets the disc of radius `r` around `c`.
fn elements_near(mesh: &TriMesh, c: [f64; 2], r: f64) -> Vec<usize> {
    (0..mesh.elements.len())
        .filter(|&e| {
            let t = mesh.triangle(e).corners;
            let (x0, x1) = (
                t.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
                t.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max),
            );
            let (y0, y1) = (
                t.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min),
                t.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max),
            );
            x1 >= c[0] - r && x0 <= c[0] + r && y1 >= c[1] - r && y0 <= c[1] + r
        })
        .collect()
}

/// The element among `candidates` that contains `x`, with its area coordinates.
fn locate(mesh: &TriMesh, candidates: &[usize], x: [f64; 2]) -> Option<(usize, [f64; 3])> {
    candidates
        .iter()
        .map(|&e| (e, mesh.triangle(e).area_coordinates(x)))
        .filter(|(_, l)| l.iter().all(|&v| v >= -1e-12))
        .max_by(|a, b| {
            let ma = a.1.iter().copied().fold(f64::INFINITY, f64::min);
            let mb = b.1.iter().copied().fold(f64::INFINITY, f64::min);
            ma.total_cmp(&mb).then(b.0.cmp(&a.0))
        })
}

/// Evaluate the tip rule at `tip` of the solved mesh.
pub fn evaluate(sol: &Elastic, tip: &Tip, rule: &TipRule) -> Result<TipStress, TipError> {
    evaluate_nodal(sol.mesh(), &sol.recovered_stress(), tip, rule)
}

/// Evaluate the tip rule at `tip` on the nodal stress field `nodal` of
/// `mesh` (P2-interpolated; e.g. a poro-elastic state's effective stress
/// σ′ = σ + α p m): the same reading as [`evaluate`].
pub fn evaluate_nodal(
    mesh: &TriMesh,
    nodal: &[[f64; 3]],
    tip: &Tip,
    rule: &TipRule,
) -> Result<TipStress, TipError> {
    let r = rule.ring_radius;
    let candidates = elements_near(mesh, tip.point, 1.01 * r);
    let phi0 = tip.direction[1].atan2(tip.direction[0]);
    let mut ring_h = 0.0f64;
    // σ at the ring point of angle θ from the crack's direction.
    let mut stress_on_ring = |theta: f64| -> Result<([f64; 3], usize), TipError> {
        let psi = phi0 + theta;
        let x = [tip.point[0] + r * psi.cos(), tip.point[1] + r * psi.sin()];
        let (e, l) = locate(mesh, &candidates, x).ok_or(TipError::Outside {
            radius: r,
            x: x[0],
            y: x[1],
        })?;
        ring_h = ring_h.max(mesh.element_size(e));
        Ok((interpolate(mesh, nodal, e, l), e))
    };
    let hoop = |s: [f64; 3], t: [f64; 2]| {
        s[0] * t[0] * t[0] + s[1] * t[1] * t[1] + 2.0 * s[2] * t[0] * t[1]
    };
    let n = rule.samples.max(4 * HARMONIC_BASIS);
    let dtheta = 2.0 * PI / n as f64;
    // Samples at θ_k = −π + (k + ½)Δθ: never on the crack faces (θ = ±π).
    let mut a = Mat::<f64>::zeros(n, HARMONIC_BASIS);
    let mut b = Mat::<f64>::zeros(n, 3);
    for k in 0..n {
        let theta = -PI + (k as f64 + 0.5) * dtheta;
        let (s, _) = stress_on_ring(theta)?;
        for (j, v) in harmonics(theta).iter().enumerate() {
            a[(k, j)] = *v;
        }
        for r in 0..3 {
            b[(k, r)] = s[r];
        }
    }
    if ring_h > 0.5 * r {
        return Err(TipError::CoarseRing {
            h: ring_h,
            radius: r,
        });
    }
    let coefficients = a.qr().solve_lstsq(&b);
    let smoothed = |theta: f64| {
        let h = harmonics(theta);
        let mut s = [0.0; 3];
        for r in 0..3 {
            s[r] = (0..HARMONIC_BASIS)
                .map(|j| h[j] * coefficients[(j, r)])
                .sum();
        }
        let psi = phi0 + theta;
        (s, hoop(s, [-psi.sin(), psi.cos()]))
    };
    // The hoop maximum of the smoothed field: a scan at 0.1°, then a parabola.
    let m = 3600;
    let step = 2.0 * PI / m as f64;
    let values: Vec<f64> = (0..m)
        .map(|k| smoothed(-PI + (k as f64 + 0.5) * step).1)
        .collect();
    let k = (0..m)
        .max_by(|&x, &y| values[x].total_cmp(&values[y]).then(y.cmp(&x)))
        .expect("scan points");
    let mut theta_star = -PI + (k as f64 + 0.5) * step;
    if k > 0 && k + 1 < m {
        let (fm, f0, fp) = (values[k - 1], values[k], values[k + 1]);
        let denom = fm - 2.0 * f0 + fp;
        if denom < 0.0 {
            theta_star += (0.5 * (fm - fp) / denom).clamp(-1.0, 1.0) * step;
        }
    }
    let (s, hoop_max) = smoothed(theta_star);
    let (sigma1, _, angle1) = principal(s);
    let psi = phi0 + theta_star;
    let mut advance = [-angle1.sin(), angle1.cos()];
    if advance[0] * psi.cos() + advance[1] * psi.sin() < 0.0 {
        advance = [-advance[0], -advance[1]];
    }
    let kink = {
        let a = advance[1].atan2(advance[0]) - phi0;
        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
    };
    Ok(TipStress {
        hoop_max,
        hoop_angle: theta_star,
        sigma1,
        advance,
        kink,
        exceeds: sigma1 > rule.tensile_strength,
    })
}

/// Erdogan & Sih's kink angle θ = 2 arctan[(1 − √(1 + 8r²))/(4r)], r = K_II/K_I (radians).
pub fn erdogan_sih(ratio: f64) -> f64 {
    if ratio == 0.0 {
        return 0.0;
    }
    2.0 * ((1.0 - (1.0 + 8.0 * ratio * ratio).sqrt()) / (4.0 * ratio)).atan()
}
