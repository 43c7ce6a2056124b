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
//!    ∂σ_θθ/∂θ = −(3/2) σ_rθ), so e_θ is a principal direction there and
//!    the radial direction is normal to it: advancing normal to σ₁ *at the
//!    point of the ring where σ₁ is hoop and largest* is the maximum
//!    tangential stress criterion of Erdogan & Sih. The advance direction is
//!    computed as the paper states it: normal to σ₁ at θ* (the sign pointing
//!    away from the tip). σ_θθ(θ*) is σ₁ unless the radial stress there is
//!    larger: a positive T-stress (the stress along the crack: a long edge
//!    crack, a bending ligament) makes σ_rr > σ_θθ at θ* on a nearly mode-I
//!    tip, where the two differ by the T-stress and (K_II/K_I)² terms only.
//!    σ₁ is then radial, and "normal to σ₁" would turn the crack by ±90°,
//!    the sign set by rounding (a dry edge crack from a corner at 45° did:
//!    kinks +78°, −68° where θ* was −9°). So the advance is normal to the
//!    principal axis nearer e_θ(θ*), σ₁'s where σ₁ is hoop (every validated
//!    case: the same numbers), else σ₂'s. Near σ_rr = σ_θθ the principal
//!    axes at θ* are ill-conditioned, so the kink there can differ from θ*
//!    by more than elsewhere (by ½ atan(2σ_rθ/(σ_θθ − σ_rr)));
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

/// The largest element on the ring of radius r_c around `tip`, at the
/// rule's sample points, in the measure the mesher's size field bounds
/// ([`TriMesh::element_area_size`]): what [`TipError::CoarseRing`] checks
/// (h ≤ r_c/2) before the stress is read, so that a mesh whose size field
/// meets `crack_path.mesh`'s check on the ring passes it.
pub fn ring_resolution(mesh: &TriMesh, tip: &Tip, rule: &TipRule) -> Result<f64, TipError> {
    let r = rule.ring_radius;
    let candidates = elements_near(mesh, tip.point, 1.01 * r);
    let phi0 = tip.direction[1].atan2(tip.direction[0]);
    let n = rule.samples.max(4 * HARMONIC_BASIS);
    let dtheta = 2.0 * PI / n as f64;
    let mut ring_h = 0.0f64;
    for k in 0..n {
        let psi = phi0 - PI + (k as f64 + 0.5) * dtheta;
        let (e, _) = locate_on_ring(mesh, &candidates, tip.point, r, psi)?;
        ring_h = ring_h.max(mesh.element_area_size(e));
    }
    Ok(ring_h)
}

/// The element and area coordinates of the point at polar angle `psi` on
/// the ring of radius `r` about `centre`, among `candidates`; a point
/// outside the mesh is [`TipError::Outside`].
fn locate_on_ring(
    mesh: &TriMesh,
    candidates: &[usize],
    centre: [f64; 2],
    r: f64,
    psi: f64,
) -> Result<(usize, [f64; 3]), TipError> {
    let x = [centre[0] + r * psi.cos(), centre[1] + r * psi.sin()];
    locate(mesh, candidates, x).ok_or(TipError::Outside {
        radius: r,
        x: x[0],
        y: x[1],
    })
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
    let ring_h = ring_resolution(mesh, tip, rule)?;
    if ring_h > 0.5 * r {
        return Err(TipError::CoarseRing {
            h: ring_h,
            radius: r,
        });
    }
    let candidates = elements_near(mesh, tip.point, 1.01 * r);
    let phi0 = tip.direction[1].atan2(tip.direction[0]);
    // σ at the ring point of angle θ from the crack's direction.
    let stress_on_ring = |theta: f64| -> Result<([f64; 3], usize), TipError> {
        let (e, l) = locate_on_ring(mesh, &candidates, tip.point, r, phi0 + theta)?;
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
    // The principal axis nearer the hoop direction e_θ(θ*): σ₁'s, unless
    // the radial stress there exceeds the hoop stress (module docs, step 2).
    let e_theta = [-psi.sin(), psi.cos()];
    let along = angle1.cos() * e_theta[0] + angle1.sin() * e_theta[1];
    let hoop_axis = if along.abs() >= std::f64::consts::FRAC_1_SQRT_2 {
        angle1
    } else {
        angle1 + 0.5 * PI
    };
    let (advance, kink) = normal_to_sigma1(hoop_axis, [psi.cos(), psi.sin()], phi0);
    Ok(TipStress {
        hoop_max,
        hoop_angle: theta_star,
        sigma1,
        advance,
        kink,
        exceeds: sigma1 > rule.tensile_strength,
    })
}

/// The unit vector normal to σ₁ (whose direction makes the angle `angle1`
/// with x) on the side of `towards`, and its angle from the crack's
/// direction `phi0` in (−π, π]: the advance and the kink.
fn normal_to_sigma1(angle1: f64, towards: [f64; 2], phi0: f64) -> ([f64; 2], f64) {
    let mut advance = [-angle1.sin(), angle1.cos()];
    if advance[0] * towards[0] + advance[1] * towards[1] < 0.0 {
        advance = [-advance[0], -advance[1]];
    }
    let a = advance[1].atan2(advance[0]) - phi0;
    (advance, (a + PI).rem_euclid(2.0 * PI) - PI)
}

/// The advance of `tip` normal to σ₁ of the stress `s` AT the tip point
/// (the paper's rule read literally), away from the crack: the advance
/// direction and the kink. Well defined where the stress at the tip is
/// bounded, at the end of a cohesive crack whose tip edge is bonded (the
/// hydraulic crack, `model` module docs); at a traction-free tip the
/// stress is singular and the ring rule ([`evaluate_nodal`]) applies.
pub fn advance_at_tip(s: [f64; 3], tip: &Tip) -> ([f64; 2], f64) {
    let (_, _, angle1) = principal(s);
    let phi0 = tip.direction[1].atan2(tip.direction[0]);
    normal_to_sigma1(angle1, tip.direction, phi0)
}

/// The stress at `point` as its non-local average over the disc of radius
/// `radius`: the nodal field `nodal` (P2-interpolated in each element),
/// weighted by the Gaussian exp(−r²/(2ℓ²)), ℓ = radius/3 (e^{−4.5} ≈ 0.011
/// at the disc's edge, where the integration stops), over every element
/// quadrature point (degree-4 rule) within the disc:
///
/// ```text
/// σ̄(x₀) = ∫ w(|x − x₀|) σ(x) dA / ∫ w(|x − x₀|) dA,   w(r) = exp(−r²/(2ℓ²))
/// ```
///
/// the non-local stress of cohesive crack growth (Wells & Sluys 2001: the
/// direction of a cohesive crack's advance normal to σ₁ of the Gaussian
/// average of the stress around its tip). Being an integral, it does not
/// depend on where the mesh puts its nodes: for a field symmetric about the
/// crack line its shear part vanishes up to the discretization error of the
/// field itself (measured on the KGD: docs/validation-crack-path.md). It is
/// the value at the point to O(ℓ² ∇²σ); a linear field is reproduced to the
/// truncation at the disc's edge. `None` when no quadrature point lies
/// within `radius`.
pub fn weighted_stress(
    mesh: &TriMesh,
    nodal: &[[f64; 3]],
    point: [f64; 2],
    radius: f64,
) -> Option<[f64; 3]> {
    let two_ell_sq = 2.0 * (radius / 3.0).powi(2);
    let rule = crate::numerics::tri::p2::rule_degree4();
    let (mut sum, mut weight) = ([0.0; 3], 0.0);
    for e in 0..mesh.elements.len() {
        let t = mesh.triangle(e);
        // Skip elements whose circumscribing disc about the centroid misses
        // the averaging disc.
        let c = t.point([1.0 / 3.0; 3]);
        let reach = t
            .corners
            .iter()
            .map(|q| (q[0] - c[0]).hypot(q[1] - c[1]))
            .fold(0.0, f64::max);
        if (c[0] - point[0]).hypot(c[1] - point[1]) > radius + reach {
            continue;
        }
        for &(l, wq) in &rule {
            let x = t.point(l);
            let r2 = (x[0] - point[0]).powi(2) + (x[1] - point[1]).powi(2);
            if r2 > radius * radius {
                continue;
            }
            let w = (-r2 / two_ell_sq).exp() * wq * t.area;
            let s = super::elastic::interpolate(mesh, nodal, e, l);
            for (acc, v) in sum.iter_mut().zip(s) {
                *acc += w * v;
            }
            weight += w;
        }
    }
    (weight > 0.0).then(|| sum.map(|v| v / weight))
}

/// Erdogan & Sih's kink angle θ = 2 arctan[(1 − √(1 + 8r²))/(4r)], r = K_II/K_I (radians).
pub fn erdogan_sih(ratio: f64) -> f64 {
    if ratio == 0.0 {
        return 0.0;
    }
    2.0 * ((1.0 - (1.0 + 8.0 * ratio * ratio).sqrt()) / (4.0 * ratio)).atan()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, generate};

    /// A 2 × 2 square with a centre crack along x, graded to h = 0.02 at its tips.
    fn cracked_square() -> TriMesh {
        let domain = CrackedDomain {
            width: 2.0,
            height: 2.0,
            crack: vec![[0.8, 1.0], [1.2, 1.0]],
        };
        let sizing = MeshSizing {
            h_tip: 0.02,
            h_crack: 0.04,
            h_far: 0.3,
            grading: 0.2,
            min_angle_deg: 25.0,
        };
        generate(&domain, &sizing).unwrap()
    }

    /// The non-local average returns a constant field exactly (to
    /// round-off), a linear field's value at the point to 10⁻³ of its
    /// variation over the radius (the truncation at the disc's edge: the
    /// weighted centroid of the quadrature points inside the disc is not
    /// exactly the point), also at a crack tip and off the nodes, and the
    /// field's value, not the noise, of a field with node-to-node noise: a
    /// ±5 % alternating perturbation of σ_xy leaves it within 1 % of the
    /// field's scale.
    #[test]
    fn weighted_stress_reproduces_linear_fields_and_averages_noise() {
        let mesh = cracked_square();
        let field = |p: [f64; 2]| {
            let (x, y) = (p[0] - 1.1, p[1] - 0.9);
            [1.0 + 2.0 * x - y, -0.5 + x + 4.0 * y, 0.25 - x + 0.5 * y]
        };
        let nodal: Vec<[f64; 3]> = mesh.nodes.iter().map(|&p| field(p)).collect();
        let constant = vec![[0.3, -1.7, 0.9]; mesh.nodes.len()];
        let radius = 0.2;
        for point in [[1.2, 1.0], [1.1, 0.9], [0.37, 1.63]] {
            let s = weighted_stress(&mesh, &constant, point, radius).unwrap();
            for c in 0..3 {
                assert!((s[c] - constant[0][c]).abs() < 1e-13, "{point:?}: {s:?}");
            }
            let s = weighted_stress(&mesh, &nodal, point, radius).unwrap();
            let want = field(point);
            for c in 0..3 {
                // |∇σ| ≤ 4.2 here: 10⁻³ of its variation over the radius.
                assert!(
                    (s[c] - want[c]).abs() < 1e-3 * 4.2 * radius,
                    "{point:?} {c}: {s:?} vs {want:?}"
                );
            }
        }
        let noisy: Vec<[f64; 3]> = nodal
            .iter()
            .enumerate()
            .map(|(n, s)| [s[0], s[1], s[2] + if n % 2 == 0 { 0.05 } else { -0.05 }])
            .collect();
        let s = weighted_stress(&mesh, &noisy, [1.2, 1.0], radius).unwrap();
        let want = field([1.2, 1.0]);
        assert!((s[2] - want[2]).abs() < 0.01, "{} vs {}", s[2], want[2]);
        // No quadrature point in a tiny disc away from them: no value.
        assert_eq!(weighted_stress(&mesh, &nodal, [1.2, 1.0], 1e-9), None);
    }

    /// The advance at the tip is normal to σ₁, away from the crack: a
    /// tension σ_yy ahead of a tip pointing in +x goes straight on; σ₁ along
    /// the direction at angle φ (σ = σ₁ e eᵀ, e at φ) turns the advance to
    /// φ − 90° (the normal that points forwards for 60° ≤ φ ≤ 120°); a tip
    /// pointing in −x takes the other normal, φ + 90°, again a kink of φ − 90°.
    #[test]
    fn the_advance_at_the_tip_is_normal_to_sigma1() {
        let tip = |d: [f64; 2]| Tip {
            node: 0,
            point: [0.0, 0.0],
            direction: d,
        };
        let (a, kink) = advance_at_tip([0.2, 1.0, 0.0], &tip([1.0, 0.0]));
        assert!((a[0] - 1.0).abs() < 1e-15 && a[1].abs() < 1e-15 && kink.abs() < 1e-15);
        for phi_deg in [60.0f64, 75.0, 100.0, 120.0] {
            let phi = phi_deg.to_radians();
            let (c, s) = (phi.cos(), phi.sin());
            let stress = [c * c, s * s, c * s];
            let (a, kink) = advance_at_tip(stress, &tip([1.0, 0.0]));
            let want = phi - 0.5 * PI;
            assert!(
                (kink - want).abs() < 1e-12,
                "φ {phi_deg}: kink {kink} vs {want}"
            );
            assert!((a[0] - want.cos()).abs() < 1e-12 && (a[1] - want.sin()).abs() < 1e-12);
            let (b, back) = advance_at_tip(stress, &tip([-1.0, 0.0]));
            assert!(b[0] < 0.0, "φ {phi_deg}: {b:?}");
            // The normal at φ + 90° lies in the −x half-plane for these φ:
            // the kink from −x is again φ − 90°.
            assert!((back - want).abs() < 1e-12, "φ {phi_deg}: back {back}");
        }
    }
}
