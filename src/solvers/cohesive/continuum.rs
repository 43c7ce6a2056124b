//! Element matrices of the plane-strain Biot u–p continuum (PHYSICS.md §4 with
//! the balance laws L1–L3 and the discrete form L4; paper §2 eq. (1)–(4)):
//! Q9 displacement, Q4 pressure (inf-sup stable, needed because with
//! incompressible constituents the undrained limit is a saddle point).
//!
//! On an axis-parallel rectangle hx × hy, x = x₀ + (hx/2)(ξ + 1),
//! y = y₀ + (hy/2)(η + 1): ∂/∂x = (2/hx)∂/∂ξ, ∂/∂y = (2/hy)∂/∂η, dA = hx hy/4 dξ dη.
//!
//! * K = ∫ Bᵀ D B dA (plane strain, drained G, ν), 3×3 Gauss (exact for the
//!   rectangle: the integrand has degree ≤ 4 per direction);
//! * Q = ∫ Bᵀ m N_p dA, m = [1, 1, 0]ᵀ (L2: σ = σ′ − m p), 3×3 Gauss (exact);
//! * H = ∫ (∇N_p)ᵀ (k/μ) ∇N_p dA (L3, Darcy), 2×2 Gauss (exact);
//! * M = ∫ ρ N_a N_b dA, consistent, 3×3 Gauss (exact), ρ = (1−n)ρ_s + nρ_w (L1).
//!
//! Local DOF order of the 18 displacement DOFs: 2a + d for Q9 node a, d = x, y.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use crate::numerics::shape::{gauss_square, q4, q9};

/// Lamé constants (λ, G) of the drained skeleton from G and ν.
pub fn lame(shear: f64, nu: f64) -> (f64, f64) {
    (2.0 * shear * nu / (1.0 - 2.0 * nu), shear)
}

/// Plane-strain elasticity matrix D (Voigt: xx, yy, xy with engineering shear).
pub fn elasticity(shear: f64, nu: f64) -> [[f64; 3]; 3] {
    let (l, g) = lame(shear, nu);
    [[l + 2.0 * g, l, 0.0], [l, l + 2.0 * g, 0.0], [0.0, 0.0, g]]
}

/// Physical gradients of the Q9 shape functions at (ξ, η).
fn q9_grad(hx: f64, hy: f64, xi: f64, eta: f64) -> ([f64; 9], [[f64; 2]; 9]) {
    let (n, dn) = q9(xi, eta);
    let mut g = [[0.0; 2]; 9];
    for a in 0..9 {
        g[a] = [dn[a][0] * 2.0 / hx, dn[a][1] * 2.0 / hy];
    }
    (n, g)
}

/// Element stiffness K_e (18×18) of an hx × hy rectangle.
pub fn stiffness(hx: f64, hy: f64, shear: f64, nu: f64) -> [[f64; 18]; 18] {
    let d = elasticity(shear, nu);
    let det = 0.25 * hx * hy;
    let mut k = [[0.0; 18]; 18];
    for ([xi, eta], w) in gauss_square(3) {
        let (_, g) = q9_grad(hx, hy, xi, eta);
        // B columns: node a, dir x → [gx, 0, gy]; dir y → [0, gy, gx].
        let mut b = [[0.0; 18]; 3];
        for a in 0..9 {
            b[0][2 * a] = g[a][0];
            b[2][2 * a] = g[a][1];
            b[1][2 * a + 1] = g[a][1];
            b[2][2 * a + 1] = g[a][0];
        }
        let mut db = [[0.0; 18]; 3];
        for r in 0..3 {
            for c in 0..18 {
                db[r][c] = (0..3).map(|s| d[r][s] * b[s][c]).sum();
            }
        }
        let wt = w * det;
        for i in 0..18 {
            for j in 0..18 {
                k[i][j] += wt * (0..3).map(|r| b[r][i] * db[r][j]).sum::<f64>();
            }
        }
    }
    k
}

/// Element coupling Q_e (18×4): Q[2a + d]\[k\] = ∫ ∂N⁹_a/∂x_d N⁴_k dA.
pub fn coupling(hx: f64, hy: f64) -> [[f64; 4]; 18] {
    let det = 0.25 * hx * hy;
    let mut q = [[0.0; 4]; 18];
    for ([xi, eta], w) in gauss_square(3) {
        let (_, g) = q9_grad(hx, hy, xi, eta);
        let (np, _) = q4(xi, eta);
        for a in 0..9 {
            for d in 0..2 {
                for k in 0..4 {
                    q[2 * a + d][k] += w * det * g[a][d] * np[k];
                }
            }
        }
    }
    q
}

/// Element flow matrix H_e (4×4) with mobility k/μ.
pub fn flow(hx: f64, hy: f64, mobility: f64) -> [[f64; 4]; 4] {
    let det = 0.25 * hx * hy;
    let mut h = [[0.0; 4]; 4];
    for ([xi, eta], w) in gauss_square(2) {
        let (_, dn) = q4(xi, eta);
        let g: Vec<[f64; 2]> = dn
            .iter()
            .map(|d| [d[0] * 2.0 / hx, d[1] * 2.0 / hy])
            .collect();
        for a in 0..4 {
            for b in 0..4 {
                h[a][b] += w * det * mobility * (g[a][0] * g[b][0] + g[a][1] * g[b][1]);
            }
        }
    }
    h
}

/// Consistent scalar element mass (9×9) ∫ ρ N_a N_b dA (the same for both directions).
pub fn mass(hx: f64, hy: f64, rho: f64) -> [[f64; 9]; 9] {
    let det = 0.25 * hx * hy;
    let mut m = [[0.0; 9]; 9];
    for ([xi, eta], w) in gauss_square(3) {
        let (n, _) = q9(xi, eta);
        for a in 0..9 {
            for b in 0..9 {
                m[a][b] += w * det * rho * n[a] * n[b];
            }
        }
    }
    m
}

/// Effective stress σ′ = D ε (xx, yy, xy) at (ξ, η) from the 18 element displacements.
pub fn effective_stress(
    hx: f64,
    hy: f64,
    shear: f64,
    nu: f64,
    xi: f64,
    eta: f64,
    ue: &[f64; 18],
) -> [f64; 3] {
    let (_, g) = q9_grad(hx, hy, xi, eta);
    let mut eps = [0.0; 3];
    for a in 0..9 {
        let (ux, uy) = (ue[2 * a], ue[2 * a + 1]);
        eps[0] += g[a][0] * ux;
        eps[1] += g[a][1] * uy;
        eps[2] += g[a][1] * ux + g[a][0] * uy;
    }
    let d = elasticity(shear, nu);
    let mut s = [0.0; 3];
    for r in 0..3 {
        s[r] = (0..3).map(|c| d[r][c] * eps[c]).sum();
    }
    s
}

/// Principal stresses (σ₁ ≥ σ₂) and the angle θ₁ ∈ (−π/2, π/2] of the σ₁ direction from the x axis.
pub fn principal(s: [f64; 3]) -> (f64, f64, f64) {
    let c = 0.5 * (s[0] + s[1]);
    let r = (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt();
    let theta = 0.5 * (2.0 * s[2]).atan2(s[0] - s[1]);
    (c + r, c - r, theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Patch checks: rigid motions give zero force; a uniform strain gives
    /// the stress D ε; Q_e summed over k integrates div N (= boundary flux);
    /// H_e annihilates constants; the mass sums to ρ·area per direction.
    #[test]
    fn element_matrices_pass_patch_checks() {
        let (hx, hy, g, nu) = (0.3, 0.2, 1e9, 0.25);
        let k = stiffness(hx, hy, g, nu);
        let pos: Vec<[f64; 2]> = crate::numerics::shape::Q9_NODES
            .iter()
            .map(|p| [0.5 * hx * (p[0] + 1.0), 0.5 * hy * (p[1] + 1.0)])
            .collect();
        // Rigid translation and rotation.
        for mode in 0..3 {
            let mut u = [0.0; 18];
            for a in 0..9 {
                let (x, y) = (pos[a][0], pos[a][1]);
                let (ux, uy) = match mode {
                    0 => (1.0, 0.0),
                    1 => (0.0, 1.0),
                    _ => (-y, x),
                };
                u[2 * a] = ux;
                u[2 * a + 1] = uy;
            }
            for row in &k {
                let f: f64 = row.iter().zip(&u).map(|(a, b)| a * b).sum();
                assert!(f.abs() < 1e-6 * g, "rigid mode {mode}: force {f}");
            }
        }
        // Uniform strain εxx = 1e-3, εyy = −2e-4, γxy = 5e-4.
        let mut u = [0.0; 18];
        for a in 0..9 {
            let (x, y) = (pos[a][0], pos[a][1]);
            u[2 * a] = 1e-3 * x + 2.5e-4 * y;
            u[2 * a + 1] = -2e-4 * y + 2.5e-4 * x;
        }
        let s = effective_stress(hx, hy, g, nu, 0.3, -0.6, &u);
        let d = elasticity(g, nu);
        let want: Vec<f64> = (0..3)
            .map(|r| d[r][0] * 1e-3 + d[r][1] * -2e-4 + d[r][2] * 5e-4)
            .collect();
        for r in 0..3 {
            assert!((s[r] - want[r]).abs() < 1e-9 * g, "{s:?} vs {want:?}");
        }
        let q = coupling(hx, hy);
        // Σ_k Q[2a+d][k] = ∫ ∂N_a/∂x_d dA; summed over all nodes that is 0.
        for d in 0..2 {
            let tot: f64 = (0..9).map(|a| q[2 * a + d].iter().sum::<f64>()).sum();
            assert!(tot.abs() < 1e-14);
        }
        // u = (x, 0): Σ u·Q[.,k] = ∫ N_k dA = area/4.
        for kk in 0..4 {
            let v: f64 = (0..9).map(|a| pos[a][0] * q[2 * a][kk]).sum();
            assert!((v - hx * hy / 4.0).abs() < 1e-14);
        }
        let h = flow(hx, hy, 2.0);
        for row in &h {
            assert!(row.iter().sum::<f64>().abs() < 1e-12);
        }
        let m = mass(hx, hy, 2000.0);
        let tot: f64 = m.iter().flatten().sum();
        assert!((tot - 2000.0 * hx * hy).abs() < 1e-9);
        let (s1, s2, th) = principal([1.0, 3.0, 0.0]);
        assert_eq!((s1, s2), (3.0, 1.0));
        assert!((th.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
