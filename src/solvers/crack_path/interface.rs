//! Cohesive interface elements on the crack polyline of a P2 triangle mesh
//! (PHYSICS.md §4; issue 23): the straight-path cohesive FEM's interface
//! ([`crate::solvers::cohesive::interface`]) on an edge of any orientation,
//! with both crack faces in the model (the full domain, not the half model).
//!
//! Contract, per crack edge ([`crate::numerics::tri::mesh::CrackEdge`]: its
//! node triples (start, mid, end) on the plus face, to the left of the
//! polyline's direction, and on the minus face, to its right):
//!
//! * **Frame.** s = (x_end − x_start)/h along the polyline, n = (−s_y, s_x)
//!   its left normal, pointing from the minus face into the plus face's
//!   body. The displacement jump at a node pair is \[u\] = u⁺ − u⁻; its
//!   normal part w = \[u\]·n is the opening (positive when the faces
//!   separate), its tangential part δ = \[u\]·s the slip.
//! * **Stations.** The edge's three node pairs, Simpson-lumped with weights
//!   ℓ_a = (1, 4, 1) h/6 ([`lumped_weights`]): the cohesive FEM's nodal
//!   integration. Each station carries its own history w_max.
//! * **Normal law.** t_n(w, w_max) of [`CohesiveLaw`] (secant unloading,
//!   the closing penalty f_t/w_floor for w ≤ 0 and below w_floor), linearized
//!   in the iteration with [`CohesiveLaw::traction_and_tangent`]
//!   (t_n ≈ t + k (w′ − w), the softening slope scaled by θ) on the
//!   envelope (w ≥ w_max), with [`CohesiveLaw::traction_and_stiffness`]
//!   below it (the secant; 0 for a released station, w_max ≥ w_c, where
//!   the tangent function would return the envelope's negative slope).
//! * **Shear rule.** t_s = k_s δ with k_s the law's secant at the current
//!   opening, k_s = [`CohesiveLaw::secant`](max(w, 0), w_max): an intact
//!   interface (w_max ≤ w_floor) is stiff in both directions (the penalty
//!   f_t/w_floor), a fully released one (w_max ≥ w_c) carries no shear, and
//!   a closed released crack slides without friction. In the iteration k_s
//!   is taken at the current iterate (a secant, Picard step in δ).
//! * **Nodal forces.** The cohesive traction (effective: the solid's bond;
//!   the fluid pressure acts on the faces in addition) pulls the faces
//!   together: with Bₐ = [Rₐ, −Rₐ] mapping a station's four displacements
//!   (u⁺_x, u⁺_y, u⁻_x, u⁻_y) to its local jump (w, δ), R = [nᵀ; sᵀ], the
//!   internal force is ℓₐ Bₐᵀ t and its linearization ℓₐ Bₐᵀ diag(k_n, k_s) Bₐ
//!   ([`station_stiffness`], [`station_force`]).
//! * **Face coupling.** The crack pressure p (linear between the edge's
//!   corner stations) acts on both faces: F = ∫ N_u⁺ n N_p ds − ∫ N_u⁻ n N_p ds
//!   ([`EdgeFrame::face_coupling`], from the cohesive FEM's
//!   [`face_coupling`]); it enters the Biot coupling as Q̃ = Q + F, so the
//!   crack volume rate ∫ N_p ẇ ds appears in the mass balance through Fᵀ.
//! * **Crack flow.** The cubic law of the full channel,
//!   q = −(w³/(12μ)) ∂p/∂s, H_c = ∫ (w³/(12μ)) ∂_s N_p ∂_s N_p ds with w
//!   quadratic through the three stations ([`EdgeFrame::lubrication`], from
//!   the cohesive FEM's [`cubic_law`]).
//!
//! Nothing here assumes the plane beyond the edge's frame: a 3-D crack face
//! would replace (n, s) by (n, s₁, s₂) and the Simpson weights by the face's
//! nodal rule.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use crate::solvers::cohesive::interface::{CohesiveLaw, cubic_law, face_coupling, lumped_weights};

/// The local frame of a straight crack edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeFrame {
    /// Edge length h.
    pub length: f64,
    /// Unit tangent s, start → end (the polyline's direction).
    pub tangent: [f64; 2],
    /// Unit normal n = (−s_y, s_x), pointing into the plus face's side.
    pub normal: [f64; 2],
}

/// The displacement jump at one station in the edge's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// Opening w = \[u\]·n (positive: the faces separate).
    pub opening: f64,
    /// Slip δ = \[u\]·s.
    pub slip: f64,
}

/// The interface law at one station, linearized at the current iterate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationLaw {
    /// Normal cohesive traction t_n (Pa; positive: the faces are pulled together).
    pub normal_traction: f64,
    /// Normal iteration stiffness k_n (Pa/m; negative on the softening branch when θ > 0).
    pub normal_stiffness: f64,
    /// Shear traction t_s = k_s δ (Pa).
    pub shear_traction: f64,
    /// Shear secant stiffness k_s ≥ 0 (Pa/m).
    pub shear_stiffness: f64,
}

impl EdgeFrame {
    /// The frame of the edge from `start` to `end`.
    pub fn new(start: [f64; 2], end: [f64; 2]) -> Self {
        let (dx, dy) = (end[0] - start[0], end[1] - start[1]);
        let length = dx.hypot(dy);
        let tangent = [dx / length, dy / length];
        EdgeFrame {
            length,
            tangent,
            normal: [-tangent[1], tangent[0]],
        }
    }

    /// The Simpson weights ℓₐ = (1, 4, 1) h/6 of the three stations.
    pub fn weights(&self) -> [f64; 3] {
        lumped_weights(self.length)
    }

    /// The local jump of a global displacement jump \[u\].
    pub fn local(&self, jump: [f64; 2]) -> Jump {
        let (n, s) = (self.normal, self.tangent);
        Jump {
            opening: jump[0] * n[0] + jump[1] * n[1],
            slip: jump[0] * s[0] + jump[1] * s[1],
        }
    }

    /// The jumps at the three stations from the face displacements (start, mid, end).
    pub fn jumps(&self, plus: [[f64; 2]; 3], minus: [[f64; 2]; 3]) -> [Jump; 3] {
        [0, 1, 2].map(|a| self.local([plus[a][0] - minus[a][0], plus[a][1] - minus[a][1]]))
    }

    /// The 12 × 12 interface stiffness Σₐ ℓₐ Bₐᵀ diag(k_n, k_s) Bₐ of the edge
    /// in the local order plus (start, mid, end; x, y), then minus likewise.
    pub fn stiffness(&self, k: [(f64, f64); 3]) -> [[f64; 12]; 12] {
        let l = self.weights();
        let mut m = [[0.0; 12]; 12];
        for a in 0..3 {
            let ks = station_stiffness(self, l[a], k[a].0, k[a].1);
            let dof = |i: usize| if i < 2 { 2 * a + i } else { 6 + 2 * a + i - 2 };
            for i in 0..4 {
                for j in 0..4 {
                    m[dof(i)][dof(j)] += ks[i][j];
                }
            }
        }
        m
    }

    /// Face coupling F (12 × 2: the plus then minus face's u-DOFs as in
    /// [`Self::stiffness`], the two corner pressures): F⁺ = ∫ N_u n N_p ds,
    /// F⁻ = −∫ N_u n N_p ds (3-point Gauss, exact).
    pub fn face_coupling(&self) -> [[f64; 2]; 12] {
        let f = face_coupling(self.length);
        let mut out = [[0.0; 2]; 12];
        for a in 0..3 {
            for d in 0..2 {
                for k in 0..2 {
                    out[2 * a + d][k] = self.normal[d] * f[a][k];
                    out[6 + 2 * a + d][k] = -self.normal[d] * f[a][k];
                }
            }
        }
        out
    }

    /// The full-channel cubic-law matrix ∫ (w³/(12μ)) ∂_s N_p ∂_s N_p ds for
    /// the station openings `w` (negative openings count as 0).
    pub fn lubrication(&self, w: [f64; 3], viscosity: f64) -> [[f64; 2]; 2] {
        cubic_law(self.length, w, 12.0 * viscosity)
    }

    /// ∫ w ds over the edge for the station openings `w` (Simpson: exact for the quadratic w).
    pub fn volume(&self, w: [f64; 3]) -> f64 {
        let l = self.weights();
        (0..3).map(|a| l[a] * w[a]).sum()
    }
}

/// ℓ Bᵀ diag(k_n, k_s) B (4 × 4) on one station's (u⁺_x, u⁺_y, u⁻_x, u⁻_y).
///
/// The frame block k_n n nᵀ + k_s s sᵀ is formed as k_s I + (k_n − k_s) n nᵀ
/// (n nᵀ + s sᵀ = I): exactly symmetric in floating point (n_i n_j = n_j n_i)
/// and without the cancellation of the two products when k_n ≈ k_s (an
/// intact station's penalties), which left the off-diagonal entries
/// asymmetric by round-off of the penalty's size, beyond the assembly's
/// symmetry check.
pub fn station_stiffness(frame: &EdgeFrame, weight: f64, kn: f64, ks: f64) -> [[f64; 4]; 4] {
    let n = frame.normal;
    let mut d = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            let diagonal = if i == j { ks } else { 0.0 };
            d[i][j] = weight * (diagonal + (kn - ks) * (n[i] * n[j]));
        }
    }
    let mut m = [[0.0; 4]; 4];
    for i in 0..2 {
        for j in 0..2 {
            m[i][j] = d[i][j];
            m[2 + i][2 + j] = d[i][j];
            m[i][2 + j] = -d[i][j];
            m[2 + i][j] = -d[i][j];
        }
    }
    m
}

/// ℓ Bᵀ (r_n, r_s) (4 entries) on one station's (u⁺_x, u⁺_y, u⁻_x, u⁻_y):
/// the nodal forces of a local traction (r_n, r_s).
pub fn station_force(frame: &EdgeFrame, weight: f64, rn: f64, rs: f64) -> [f64; 4] {
    let (n, s) = (frame.normal, frame.tangent);
    let g = [0, 1].map(|d| weight * (rn * n[d] + rs * s[d]));
    [g[0], g[1], -g[0], -g[1]]
}

/// The interface law at a station (module docs: normal law and shear rule).
pub fn station_law(law: &CohesiveLaw, jump: Jump, w_max: f64, theta: f64) -> StationLaw {
    // The softening tangent on the envelope only (w ≥ w_max): below w_max a
    // released station (secant 0) unloads with zero stiffness, where
    // `traction_and_tangent` would return the envelope's slope.
    let (t, kn) = if jump.opening >= w_max {
        law.traction_and_tangent(jump.opening, w_max, theta)
    } else {
        law.traction_and_stiffness(jump.opening, w_max)
    };
    let ks = law.secant(jump.opening.max(0.0), w_max);
    StationLaw {
        normal_traction: t,
        normal_stiffness: kn,
        shear_traction: ks * jump.slip,
        shear_stiffness: ks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(v: [f64; 2], phi: f64) -> [f64; 2] {
        let (c, s) = (phi.cos(), phi.sin());
        [c * v[0] - s * v[1], s * v[0] + c * v[1]]
    }

    const LAW: CohesiveLaw = CohesiveLaw::Linear {
        tensile_strength: 1e6,
        fracture_energy: 20.0,
    };

    /// The same edge rotated by φ gives T K Tᵀ and T F (T: the block
    /// rotation of the 6 nodes), the same lubrication matrix, and the same
    /// local jumps of rotated displacements; to 10⁻¹² relative.
    /// The station block is exactly symmetric at any angle, also for equal
    /// penalties k_n = k_s (an intact station), where forming
    /// k_n n nᵀ + k_s s sᵀ directly left its off-diagonal entries asymmetric
    /// by round-off of the penalty's size.
    #[test]
    fn station_stiffness_is_exactly_symmetric() {
        for deg in [0.0, 13.0, 30.0, 45.0, 61.0, 137.0, 200.0] {
            let phi: f64 = f64::to_radians(deg);
            let frame = EdgeFrame::new([0.3, 0.1], [0.3 + phi.cos(), 0.1 + phi.sin()]);
            for (kn, ks) in [(1e13, 1e13), (1e13, 0.0), (-3e9, 1e13), (0.0, 0.0)] {
                let m = station_stiffness(&frame, 0.17, kn, ks);
                for i in 0..4 {
                    for j in 0..4 {
                        assert_eq!(m[i][j].to_bits(), m[j][i].to_bits(), "{deg}° ({i}, {j})");
                    }
                }
            }
            let m = station_stiffness(&frame, 1.0, 1e13, 1e13);
            assert!(
                m[0][1].abs() <= 1e-3,
                "equal penalties couple nothing: {}",
                m[0][1]
            );
        }
    }

    #[test]
    fn element_matrices_are_rotation_invariant() {
        let (a, b) = ([0.3, -0.2], [0.55, 0.1]);
        let base = EdgeFrame::new(a, b);
        let k = [(3e9, 1e9), (-2e8, 5e7), (7e8, 0.0)];
        let k0 = base.stiffness(k);
        let f0 = base.face_coupling();
        let l0 = base.lubrication([1e-4, 2e-4, 0.5e-4], 1e-3);
        let plus = [[1e-3, 2e-4], [-3e-4, 5e-4], [2e-4, -1e-4]];
        let minus = [[-2e-4, 1e-4], [4e-4, -2e-4], [0.0, 3e-4]];
        let j0 = base.jumps(plus, minus);
        let kscale = k0.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let fscale = f0.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        for phi in [0.3, 1.0, 2.0, -2.5, std::f64::consts::PI] {
            let e = EdgeFrame::new(rotate(a, phi), rotate(b, phi));
            assert!((e.length - base.length).abs() < 1e-14);
            let (c, s) = (phi.cos(), phi.sin());
            // T: 12 × 12 block diagonal with the 2 × 2 rotation.
            let mut t = [[0.0; 12]; 12];
            for blk in 0..6 {
                t[2 * blk][2 * blk] = c;
                t[2 * blk][2 * blk + 1] = -s;
                t[2 * blk + 1][2 * blk] = s;
                t[2 * blk + 1][2 * blk + 1] = c;
            }
            let kr = e.stiffness(k);
            let fr = e.face_coupling();
            for i in 0..12 {
                for j in 0..12 {
                    let want: f64 = (0..12)
                        .flat_map(|p| (0..12).map(move |q| (p, q)))
                        .map(|(p, q)| t[i][p] * k0[p][q] * t[j][q])
                        .sum();
                    assert!(
                        (kr[i][j] - want).abs() < 1e-12 * kscale,
                        "φ {phi}: K[{i}][{j}]"
                    );
                }
                for kk in 0..2 {
                    let want: f64 = (0..12).map(|p| t[i][p] * f0[p][kk]).sum();
                    assert!((fr[i][kk] - want).abs() < 1e-12 * fscale, "φ {phi}: F[{i}]");
                }
            }
            let lr = e.lubrication([1e-4, 2e-4, 0.5e-4], 1e-3);
            for i in 0..2 {
                for j in 0..2 {
                    assert!((lr[i][j] - l0[i][j]).abs() < 1e-12 * l0[0][0].abs());
                }
            }
            let jr = e.jumps(plus.map(|v| rotate(v, phi)), minus.map(|v| rotate(v, phi)));
            for a in 0..3 {
                assert!((jr[a].opening - j0[a].opening).abs() < 1e-12 * 1e-3);
                assert!((jr[a].slip - j0[a].slip).abs() < 1e-12 * 1e-3);
            }
        }
    }

    /// A rigid motion of both faces (translation and rotation about any
    /// point, applied to coincident nodes) gives no jump; a rigid sliding of
    /// the plus face along the edge gives the slip and no opening; and the
    /// stiffness annihilates both rigid motions of the pair and gives no
    /// normal force for the sliding.
    #[test]
    fn rigid_jumps_give_no_opening() {
        let e = EdgeFrame::new([0.2, 0.4], [0.5, 0.8]);
        let x = [[0.2, 0.4], [0.35, 0.6], [0.5, 0.8]];
        let (c, r) = ([0.1, -0.3], 1e-3);
        let rigid = x.map(|p| [2e-3 - r * (p[1] - c[1]), -1e-3 + r * (p[0] - c[0])]);
        for j in e.jumps(rigid, rigid) {
            assert_eq!((j.opening, j.slip), (0.0, 0.0));
        }
        let d = 1e-3;
        let slide = rigid.map(|u| [u[0] + d * e.tangent[0], u[1] + d * e.tangent[1]]);
        for j in e.jumps(slide, rigid) {
            assert!(
                j.opening.abs() < 1e-18 && (j.slip - d).abs() < 1e-18,
                "{j:?}"
            );
        }
        let k = e.stiffness([(3e9, 1e9); 3]);
        let mut v = [0.0; 12];
        for a in 0..3 {
            for dd in 0..2 {
                v[2 * a + dd] = rigid[a][dd];
                v[6 + 2 * a + dd] = rigid[a][dd];
            }
        }
        for row in &k {
            let f: f64 = row.iter().zip(&v).map(|(a, b)| a * b).sum();
            assert!(f.abs() < 1e-9 * 3e9 * 1e-3, "rigid force {f}");
        }
        // The sliding: forces along s only, ℓₐ k_s d on the plus face.
        for a in 0..3 {
            for dd in 0..2 {
                v[2 * a + dd] = slide[a][dd];
            }
        }
        let l = e.weights();
        for a in 0..3 {
            let f = [0, 1].map(|dd| (0..12).map(|j| k[2 * a + dd][j] * v[j]).sum::<f64>());
            let fn_ = f[0] * e.normal[0] + f[1] * e.normal[1];
            let fs = f[0] * e.tangent[0] + f[1] * e.tangent[1];
            assert!(fn_.abs() < 1e-9 * l[a] * 1e9 * d, "normal force {fn_}");
            assert!((fs - l[a] * 1e9 * d).abs() < 1e-9 * l[a] * 1e9 * d);
        }
    }

    /// An inclined edge opened uniformly from 0 to 1.05 w_c in 2·10⁵ steps:
    /// the work of its stations' normal forces is G_F h to the law's own
    /// integration error (the penalty branch below w_floor stores
    /// ½ f_t w_floor instead of ≈ f_t w_floor: ∫ t dw = (1 − 5·10⁻⁵) G_F,
    /// cohesive::interface's test), tolerance 10⁻⁴; the traction is zero
    /// beyond w_c, and a fully released station carries no shear.
    #[test]
    fn dissipated_energy_is_the_fracture_energy() {
        let e = EdgeFrame::new([1.0, 1.0], [1.3, 1.4]);
        let wc = LAW.critical_opening();
        let l = e.weights();
        let steps = 200_000;
        // The work of the stations' normal forces over the opening (trapezoids).
        let mut normal = 0.0;
        let mut wm = 0.0f64;
        let mut last = (0.0, 0.0);
        for k in 1..=steps {
            let w = 1.05 * wc * f64::from(k) / f64::from(steps);
            let mut t = 0.0;
            for a in 0..3 {
                let s = station_law(
                    &LAW,
                    Jump {
                        opening: w,
                        slip: 0.0,
                    },
                    wm,
                    1.0,
                );
                let f = station_force(&e, l[a], s.normal_traction, 0.0);
                t += f[0] * e.normal[0] + f[1] * e.normal[1];
            }
            wm = wm.max(w);
            normal += 0.5 * (t + last.1) * (w - last.0);
            last = (w, t);
        }
        let gf = LAW.fracture_energy() * e.length;
        let rel = (normal - gf).abs() / gf;
        assert!(rel < 1e-4, "∫ t dw = {normal} vs G_F h = {gf} ({rel:e})");
        let released = station_law(
            &LAW,
            Jump {
                opening: 1.1 * wc,
                slip: 1e-3,
            },
            1.1 * wc,
            1.0,
        );
        assert_eq!(released.normal_traction, 0.0);
        assert_eq!(
            (released.shear_traction, released.shear_stiffness),
            (0.0, 0.0)
        );
        let intact = station_law(
            &LAW,
            Jump {
                opening: 0.0,
                slip: 1e-9,
            },
            0.0,
            1.0,
        );
        let pen = LAW.strength() / LAW.w_floor();
        assert_eq!(
            (intact.normal_stiffness, intact.shear_stiffness),
            (pen, pen)
        );
    }

    /// For a uniform opening w the cubic-law matrix gives the nodal fluxes of
    /// q = −(w³/(12μ)) ∂p/∂s exactly for any linear p (q out of the start
    /// node, into the end node), and nothing for a constant p.
    #[test]
    fn lubrication_is_exact_for_linear_pressure() {
        let e = EdgeFrame::new([0.0, 0.0], [-0.3, 0.4]);
        let (w, mu) = (2e-4, 1e-3);
        let hc = e.lubrication([w; 3], mu);
        let (p0, p1) = (3e5, 1e5);
        let q = -(w * w * w / (12.0 * mu)) * (p1 - p0) / e.length;
        let r = [0, 1].map(|i| hc[i][0] * p0 + hc[i][1] * p1);
        assert!((r[0] - q).abs() < 1e-12 * q.abs() && (r[1] + q).abs() < 1e-12 * q.abs());
        let c = [0, 1].map(|i| hc[i][0] * p0 + hc[i][1] * p0);
        assert!(c[0].abs() < 1e-12 * q.abs() && c[1].abs() < 1e-12 * q.abs());
        // The full channel carries twice the half model's flux.
        let half = crate::solvers::cohesive::interface::lubrication(e.length, [w; 3], mu);
        assert!((hc[0][0] - 2.0 * half[0][0]).abs() < 1e-12 * hc[0][0]);
        // F sums over the pressures to ±n times the Simpson weights.
        let f = e.face_coupling();
        for (a, la) in e.weights().iter().enumerate() {
            for d in 0..2 {
                assert!((f[2 * a + d][0] + f[2 * a + d][1] - la * e.normal[d]).abs() < 1e-15);
                assert!(
                    (f[6 + 2 * a + d][0] + f[6 + 2 * a + d][1] + la * e.normal[d]).abs() < 1e-15
                );
            }
        }
    }
}
