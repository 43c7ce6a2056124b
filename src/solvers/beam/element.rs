//! Euler–Bernoulli beam elements on a Winkler foundation (PHYSICS.md §5, SI units).
//!
//! # Model
//!
//! A beam of length L, bending stiffness EJ and mass per length ρA rests on a
//! Winkler foundation of stiffness k (N/m per m of length per m of opening)
//! over its bonded part (k = 0 over the open crack [0, xᵢ]):
//!
//! ```text
//!     EJ v'''' + k v = q(x, t) − ρA v̈            (B1)
//!     v'' = v''' = 0 at x = 0 and x = L           (B3, free–free)
//!     λ = (k / (4 EJ))^{1/4}
//! ```
//!
//! The free–free conditions are natural: no DOF is constrained. Without any
//! foundation the stiffness matrix is therefore singular (two rigid-body
//! modes); with some bonded elements it is positive definite.
//!
//! # Sign conventions
//!
//! * x runs from the cracked end (x = 0) to x = L; v is positive upward, i.e. in
//!   the opening direction; θ = v′ (positive when v increases with x).
//! * A distributed load q is positive in the +v direction (it opens the crack).
//! * A point force P at x = 0 is the nodal load +P on DOF v of node 0.
//! * An end moment M₀ in Hetényi's convention (see [`hetenyi`]) is the nodal
//!   load **−M₀** on DOF θ of node 0: a positive M₀ turns the end towards
//!   θ(0) < 0 and lifts it (v(0) = 2λ²M₀/k > 0), which is the work-conjugate
//!   of a nodal moment −M₀ on θ (reciprocity: θ(0) from a unit force is
//!   −2λ²/k, so v(0) from a nodal moment m is −2λ²m/k).
//!
//! # Discretization
//!
//! A uniform mesh of 2-node C¹ Hermite elements of length l, DOFs (v, θ) per
//! node, global DOF index 2·node + {0 (v), 1 (θ)}. In local coordinate
//! s ∈ [0, l], ξ = s/l, the cubic Hermite shape functions are
//!
//! ```text
//!     N₁ = 1 − 3ξ² + 2ξ³      N₂ = l (ξ − 2ξ² + ξ³)
//!     N₃ = 3ξ² − 2ξ³          N₄ = l (−ξ² + ξ³)
//! ```
//!
//! and, with element DOF order (v₁, θ₁, v₂, θ₂), the element matrices are
//!
//! ```text
//!                 [  12    6l   −12    6l  ]
//!     K_e = EJ/l³ [  6l   4l²   −6l   2l²  ]      ∫ EJ N″ᵢ N″ⱼ ds
//!                 [ −12   −6l    12   −6l  ]
//!                 [  6l   2l²   −6l   4l²  ]
//!
//!                     [ 156    22l    54   −13l ]
//!     M_e = ρA l/420  [ 22l    4l²   13l   −3l² ]   ∫ ρA Nᵢ Nⱼ ds
//!                     [  54    13l   156   −22l ]
//!                     [ −13l  −3l²  −22l    4l² ]
//!
//!     F_e = k l/420 · [same pattern as M_e]          ∫ k Nᵢ Nⱼ ds
//!
//!     f_e = q l [ 1/2, l/12, 1/2, −l/12 ]            ∫ q Nᵢ ds
//! ```
//!
//! The consistent Winkler matrix F_e is exactly (k/ρA)·M_e, so on a fully
//! bonded beam every eigenvalue ω² of K φ = ω² M φ is shifted by exactly k/ρA.

use crate::numerics::quadrature::gauss_legendre;
use crate::numerics::sparse::{SymMatrix, TripletBuilder};

/// A uniform mesh of 2-node C¹ Hermite elements; DOFs per node (v, θ = v′), global DOF 2·node + {0, 1}.
#[derive(Debug, Clone)]
pub struct BeamMesh {
    /// Beam length L (m).
    pub length: f64,
    /// Number of elements (≥ 1 for a meaningful mesh; 0 gives one node and no elements).
    pub elements: usize,
}

impl BeamMesh {
    /// Element length l = L / elements (L itself when `elements` is 0).
    pub fn element_length(&self) -> f64 {
        self.length / self.elements.max(1) as f64
    }

    /// Number of global DOFs, 2(elements + 1).
    pub fn dofs(&self) -> usize {
        2 * (self.elements + 1)
    }

    /// Abscissa of node `node` (node · l; not clamped to [0, L]).
    pub fn node_x(&self, node: usize) -> f64 {
        node as f64 * self.element_length()
    }
}

/// Element matrices on an element of length l (4×4, DOF order v₁, θ₁, v₂, θ₂): bending stiffness EJ/l³ [12 6l −12 6l; …].
pub fn stiffness(ej: f64, l: f64) -> [[f64; 4]; 4] {
    let c = ej / (l * l * l);
    let l2 = l * l;
    [
        [12.0 * c, 6.0 * l * c, -12.0 * c, 6.0 * l * c],
        [6.0 * l * c, 4.0 * l2 * c, -6.0 * l * c, 2.0 * l2 * c],
        [-12.0 * c, -6.0 * l * c, 12.0 * c, -6.0 * l * c],
        [6.0 * l * c, 2.0 * l2 * c, -6.0 * l * c, 4.0 * l2 * c],
    ]
}

/// The consistent pattern (c l/420)[156 22l 54 −13l; …] shared by mass and foundation.
fn consistent_pattern(c: f64, l: f64) -> [[f64; 4]; 4] {
    let a = c * l / 420.0;
    let l2 = l * l;
    [
        [156.0 * a, 22.0 * l * a, 54.0 * a, -13.0 * l * a],
        [22.0 * l * a, 4.0 * l2 * a, 13.0 * l * a, -3.0 * l2 * a],
        [54.0 * a, 13.0 * l * a, 156.0 * a, -22.0 * l * a],
        [-13.0 * l * a, -3.0 * l2 * a, -22.0 * l * a, 4.0 * l2 * a],
    ]
}

/// Consistent element mass matrix ρA l/420 [156 22l 54 −13l; 22l 4l² 13l −3l²; 54 13l 156 −22l; −13l −3l² −22l 4l²].
pub fn consistent_mass(rho_a: f64, l: f64) -> [[f64; 4]; 4] {
    consistent_pattern(rho_a, l)
}

/// Consistent element Winkler-foundation matrix k l/420 [same pattern as the mass].
pub fn foundation(k: f64, l: f64) -> [[f64; 4]; 4] {
    consistent_pattern(k, l)
}

/// Consistent element load of a uniform q over the whole element: q l [1/2, l/12, 1/2, −l/12].
pub fn uniform_load(q: f64, l: f64) -> [f64; 4] {
    [
        q * l / 2.0,
        q * l * l / 12.0,
        q * l / 2.0,
        -q * l * l / 12.0,
    ]
}

/// Hermite shape functions on [0, l] at local coordinate s ∈ [0, l]: values and their 2nd derivatives d²/ds² (for curvature) — used to evaluate v(x) and v″(x) inside elements.
pub fn hermite(s: f64, l: f64) -> ([f64; 4], [f64; 4]) {
    let x = s / l;
    let x2 = x * x;
    let x3 = x2 * x;
    let n = [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l * (x - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l * (-x2 + x3),
    ];
    let il2 = 1.0 / (l * l);
    let d2 = [
        (-6.0 + 12.0 * x) * il2,
        (-4.0 + 6.0 * x) / l,
        (6.0 - 12.0 * x) * il2,
        (-2.0 + 6.0 * x) / l,
    ];
    (n, d2)
}

/// Assemble K_beam + Σ_e `foundation_scale[e]`·F_e + c_M·M as a SymMatrix (c_M = `mass_coefficient` ≥ 0, 0 for statics); element e is bonded iff `foundation_scale[e]` ≠ 0, missing entries count as 0 (unbonded), extra ones are ignored; never panics.
///
/// `foundation_scale[e]` multiplies element e's foundation F_e(k, l): 1 for an
/// intact bonded element, 0 for an open one, anything in between to soften one
/// element. Values are used as given (non-finite values are not filtered; a
/// later [`crate::numerics::sparse::LdltFactor::new`] reports them). Every
/// element contributes its full 4×4 block of stiffness, foundation and mass
/// entries (explicit zeros when scaled by 0), so the sparsity pattern depends
/// only on the mesh: matrices assembled with different scales or mass
/// coefficients satisfy [`SymMatrix::same_pattern`].
pub fn assemble(
    mesh: &BeamMesh,
    ej: f64,
    rho_a: f64,
    k: f64,
    foundation_scale: &[f64],
    mass_coefficient: f64,
) -> SymMatrix {
    let l = mesh.element_length();
    let ke = stiffness(ej, l);
    let fe = foundation(k, l);
    let me = consistent_mass(rho_a, l);
    let mut b = TripletBuilder::with_capacity(mesh.dofs(), 16 * mesh.elements);
    for e in 0..mesh.elements {
        let s = foundation_scale.get(e).copied().unwrap_or(0.0);
        let base = 2 * e;
        for i in 0..4 {
            for j in 0..4 {
                let v = ke[i][j] + s * fe[i][j] + mass_coefficient * me[i][j];
                b.add(base + i, base + j, v);
            }
        }
    }
    b.build()
}

/// The consistent mass matrix alone, as a SymMatrix.
pub fn mass_matrix(mesh: &BeamMesh, rho_a: f64) -> SymMatrix {
    let me = consistent_mass(rho_a, mesh.element_length());
    let mut b = TripletBuilder::with_capacity(mesh.dofs(), 16 * mesh.elements);
    for e in 0..mesh.elements {
        let base = 2 * e;
        for (i, row) in me.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                b.add(base + i, base + j, v);
            }
        }
    }
    b.build()
}

/// Consistent nodal load of a uniform q on [x0, L] (q = 0 elsewhere); x0 ≤ 0 (or NaN) loads the whole beam, x0 ≥ L gives zeros.
///
/// Elements entirely in [x0, L] get [`uniform_load`]; the element containing
/// x0 gets the exact integral ∫_{x0}^{end} q Nᵢ ds (3-point Gauss–Legendre on
/// the loaded part, exact for the cubic Nᵢ).
pub fn load_vector(mesh: &BeamMesh, q: f64, x0: f64) -> Vec<f64> {
    let mut f = vec![0.0; mesh.dofs()];
    if mesh.elements == 0 {
        return f;
    }
    let l = mesh.element_length();
    // f64::max returns the non-NaN operand, so a NaN x0 becomes 0.
    let x0 = x0.max(0.0);
    let full = uniform_load(q, l);
    let (gx, gw) = gauss_legendre(3);
    for e in 0..mesh.elements {
        let xa = mesh.node_x(e);
        let xb = if e + 1 == mesh.elements {
            mesh.length
        } else {
            mesh.node_x(e + 1)
        };
        let fe = if x0 <= xa {
            full
        } else if x0 >= xb {
            continue;
        } else {
            // Loaded part s ∈ [a, l] of the local coordinate.
            let a = x0 - xa;
            let half = 0.5 * (l - a);
            let mid = 0.5 * (l + a);
            let mut acc = [0.0; 4];
            for (xi, wi) in gx.iter().zip(&gw) {
                let (n, _) = hermite(mid + half * xi, l);
                for i in 0..4 {
                    acc[i] += wi * half * q * n[i];
                }
            }
            acc
        };
        for i in 0..4 {
            f[2 * e + i] += fe[i];
        }
    }
    f
}

/// Dense copy of a SymMatrix (both triangles).
fn to_dense(a: &SymMatrix) -> faer::Mat<f64> {
    let n = a.n();
    let mut m = faer::Mat::<f64>::zeros(n, n);
    let (cp, ri, vals) = (a.col_ptr(), a.row_idx(), a.values());
    for j in 0..n {
        for p in cp[j] as usize..cp[j + 1] as usize {
            let i = ri[p] as usize;
            m[(i, j)] = vals[p];
            m[(j, i)] = vals[p];
        }
    }
    m
}

/// Why [`natural_frequencies`] cannot compute the frequencies.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrequencyError {
    /// K and M of different sizes.
    #[error("natural_frequencies: K is {k}×{k} but M is {m}×{m}")]
    Sizes {
        /// Order of K.
        k: usize,
        /// Order of M.
        m: usize,
    },
    /// More frequencies asked than the system has.
    #[error("natural_frequencies: {count} frequencies asked of a {n}-DOF system")]
    Count {
        /// Frequencies asked.
        count: usize,
        /// DOFs.
        n: usize,
    },
    /// A NaN or infinite entry.
    #[error("natural_frequencies: non-finite matrix entry")]
    NonFinite,
    /// M has no Cholesky factor.
    #[error("natural_frequencies: M is not positive definite ({0})")]
    MassNotDefinite(String),
    /// The dense eigensolver failed.
    #[error("natural_frequencies: eigensolver failed ({0})")]
    Eigensolver(String),
}

/// Natural frequencies ω (rad/s), lowest first, of K φ = ω² M φ, the first `count` of them (dense: Cholesky M = L Lᵀ, eigenvalues of L⁻¹ K L⁻ᵀ); rigid-body modes (free–free, no foundation) come out as ω ≈ 0 (callers skip them).
///
/// Uses faer's dense `Mat::llt(Side::Lower)` and
/// `Mat::self_adjoint_eigenvalues(Side::Lower)`; cost O(n³), meant for
/// verification and modest meshes. Eigenvalues ω² that round-off makes
/// slightly negative (rigid modes) are clamped to 0 before the square root.
///
/// # Errors
/// `k_mat` and `m_mat` of different sizes, `count` larger than n, non-finite
/// entries, M not positive definite, or no convergence of the eigensolver.
pub fn natural_frequencies(
    k_mat: &SymMatrix,
    m_mat: &SymMatrix,
    count: usize,
) -> Result<Vec<f64>, FrequencyError> {
    let n = k_mat.n();
    if m_mat.n() != n {
        return Err(FrequencyError::Sizes { k: n, m: m_mat.n() });
    }
    if count > n {
        return Err(FrequencyError::Count { count, n });
    }
    if k_mat
        .values()
        .iter()
        .chain(m_mat.values())
        .any(|v| !v.is_finite())
    {
        return Err(FrequencyError::NonFinite);
    }
    if count == 0 {
        return Ok(Vec::new());
    }
    let k = to_dense(k_mat);
    let m = to_dense(m_mat);
    let llt = m
        .llt(faer::Side::Lower)
        .map_err(|e| FrequencyError::MassNotDefinite(format!("{e:?}")))?;
    let lo = llt.L();
    // Y = L⁻¹ K (forward substitution column by column).
    let mut y = k.clone();
    forward_substitute(lo, &mut y);
    // C = L⁻¹ Yᵀ = L⁻¹ K L⁻ᵀ (K symmetric).
    let mut c = y.transpose().to_owned();
    forward_substitute(lo, &mut c);
    // Symmetrize away round-off.
    for j in 0..n {
        for i in 0..j {
            let s = 0.5 * (c[(i, j)] + c[(j, i)]);
            c[(i, j)] = s;
            c[(j, i)] = s;
        }
    }
    let mut w2 = c
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .map_err(|e| FrequencyError::Eigensolver(format!("{e:?}")))?;
    w2.sort_by(f64::total_cmp);
    Ok(w2
        .into_iter()
        .take(count)
        .map(|v| v.max(0.0).sqrt())
        .collect())
}

/// Overwrite X with L⁻¹ X for lower-triangular L.
fn forward_substitute(lo: faer::MatRef<'_, f64>, x: &mut faer::Mat<f64>) {
    let n = lo.nrows();
    for col in 0..x.ncols() {
        for i in 0..n {
            let mut s = x[(i, col)];
            for p in 0..i {
                s -= lo[(i, p)] * x[(p, col)];
            }
            x[(i, col)] = s / lo[(i, i)];
        }
    }
}

/// Hetényi: deflection of a semi-infinite beam on a Winkler foundation with end shear P and end moment M₀ at ξ = 0 (positive v in the direction of P): v(ξ) = (2λ/k) e^{−λξ}[P cos λξ + λM₀(cos λξ − sin λξ)].
///
/// In the FE model, P is the nodal load +P on DOF v and M₀ the nodal load −M₀
/// on DOF θ of the end node (see the module's sign conventions).
pub fn hetenyi(xi: f64, p: f64, m0: f64, ej: f64, k: f64) -> f64 {
    let lam = (k / (4.0 * ej)).powf(0.25);
    let (s, c) = (lam * xi).sin_cos();
    2.0 * lam / k * (-lam * xi).exp() * (p * c + lam * m0 * (c - s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::LdltFactor;

    /// v(x) from the nodal DOFs u, interpolated with the Hermite functions.
    fn eval_v(mesh: &BeamMesh, u: &[f64], x: f64) -> f64 {
        let l = mesh.element_length();
        let e = ((x / l).floor() as usize).min(mesh.elements - 1);
        let (n, _) = hermite(x - mesh.node_x(e), l);
        (0..4).map(|i| n[i] * u[2 * e + i]).sum()
    }

    fn dense(a: &SymMatrix) -> Vec<Vec<f64>> {
        let n = a.n();
        (0..n)
            .map(|i| (0..n).map(|j| a.get(i, j)).collect())
            .collect()
    }

    /// Max |v_FE − v_Hetényi| over 50 points of [0, 5/λ], divided by |v(0)|.
    fn hetenyi_error(p: f64, m0: f64) -> f64 {
        let (ej, k): (f64, f64) = (10.0, 1e6);
        let lam = (k / (4.0 * ej)).powf(0.25);
        let mesh = BeamMesh {
            length: 12.0 / lam,
            elements: 400,
        };
        let a = assemble(&mesh, ej, 1.0, k, &vec![1.0; mesh.elements], 0.0);
        let fac = LdltFactor::new(&a, None).expect("bonded beam is SPD");
        let mut u = vec![0.0; mesh.dofs()];
        u[0] = p;
        u[1] = -m0;
        fac.solve_in_place(&mut u);
        let v0 = hetenyi(0.0, p, m0, ej, k);
        assert!(v0.abs() > 0.0);
        let mut err: f64 = 0.0;
        for i in 0..50 {
            let x = 5.0 / lam * i as f64 / 49.0;
            err = err.max((eval_v(&mesh, &u, x) - hetenyi(x, p, m0, ej, k)).abs());
        }
        err / v0.abs()
    }

    /// End force P: the beam is 12/λ long (far end influence ~e^{−12} ≈ 6e-6),
    /// h = 0.03/λ so the h⁴ discretization error is ~1e-7: 0.5 % is generous
    /// but a wrong sign or factor gives O(100 %).
    #[test]
    fn hetenyi_end_force() {
        let err = hetenyi_error(1.0, 0.0);
        eprintln!("Hetényi P: max rel. error {err:e}");
        assert!(err <= 5e-3, "error {err}");
    }

    /// End moment M₀ applied as −M₀ on DOF θ (the module's convention); the
    /// opposite sign would give a 200 % error.
    #[test]
    fn hetenyi_end_moment() {
        let err = hetenyi_error(0.0, 1.0);
        eprintln!("Hetényi M0: max rel. error {err:e}");
        assert!(err <= 5e-3, "error {err}");
        let both = hetenyi_error(1.0, 0.05);
        eprintln!("Hetényi P+M0: max rel. error {both:e}");
        assert!(both <= 5e-3, "error {both}");
    }

    const BETA_L: [f64; 3] = [4.7300, 7.8532, 10.9956];

    /// Free–free beam without foundation, L = 1, EJ = 10, ρA = 1, 100 elements:
    /// cubic Hermite converges as h⁴, so the FE error (~1e-7) is far below
    /// 0.5 %; the quoted βL (5 digits) are accurate to ~1e-5 relative.
    #[test]
    fn free_free_frequencies() {
        let (ej, rho_a) = (10.0, 1.0);
        let mesh = BeamMesh {
            length: 1.0,
            elements: 100,
        };
        let kk = assemble(&mesh, ej, rho_a, 0.0, &[], 0.0);
        let mm = mass_matrix(&mesh, rho_a);
        let w = natural_frequencies(&kk, &mm, 5).unwrap();
        eprintln!("free–free ω: {w:?}");
        for (i, bl) in BETA_L.iter().enumerate() {
            let exact = bl * bl * (ej / rho_a).sqrt();
            let rel = (w[i + 2] - exact).abs() / exact;
            eprintln!("mode {}: ω = {} exact {exact} rel {rel:e}", i + 1, w[i + 2]);
            assert!(rel <= 5e-3, "mode {i}: {} vs {exact}", w[i + 2]);
        }
        assert!(w[0] < 1e-3 * w[2] && w[1] < 1e-3 * w[2], "rigid {w:?}");
    }

    /// Fully bonded free–free beam: ω² = (EJ β⁴ + k)/ρA, rigid modes ω² = k/ρA
    /// (F_e = (k/ρA) M_e makes the shift exact, so only the FE error of the
    /// elastic modes, ~1e-7, and βL rounding enter; 0.5 % tolerance).
    #[test]
    fn bonded_free_free_frequencies() {
        let (ej, rho_a, k) = (10.0, 2.0, 3.0e4);
        let mesh = BeamMesh {
            length: 1.0,
            elements: 100,
        };
        let kk = assemble(&mesh, ej, rho_a, k, &vec![1.0; 100], 0.0);
        let mm = mass_matrix(&mesh, rho_a);
        let w = natural_frequencies(&kk, &mm, 5).unwrap();
        eprintln!("bonded ω: {w:?}");
        let rigid = (k / rho_a).sqrt();
        for &wi in &w[..2] {
            assert!((wi - rigid).abs() / rigid <= 5e-3, "{wi} vs {rigid}");
        }
        for (i, bl) in BETA_L.iter().enumerate() {
            let exact = ((ej * bl.powi(4) + k) / rho_a).sqrt();
            let rel = (w[i + 2] - exact).abs() / exact;
            eprintln!("mode {}: ω = {} exact {exact} rel {rel:e}", i + 1, w[i + 2]);
            assert!(rel <= 5e-3, "mode {i}: {} vs {exact}", w[i + 2]);
        }
    }

    #[test]
    fn natural_frequencies_rejects_bad_input() {
        let mesh = BeamMesh {
            length: 1.0,
            elements: 4,
        };
        let kk = assemble(&mesh, 1.0, 1.0, 0.0, &[], 0.0);
        let mm = mass_matrix(&mesh, 1.0);
        assert!(natural_frequencies(&kk, &mm, 11).is_err());
        let small = mass_matrix(
            &BeamMesh {
                length: 1.0,
                elements: 3,
            },
            1.0,
        );
        assert!(natural_frequencies(&kk, &small, 2).is_err());
        // M = 0 is not positive definite.
        assert!(natural_frequencies(&kk, &mass_matrix(&mesh, 0.0), 2).is_err());
        assert!(natural_frequencies(&kk, &mm, 0).unwrap().is_empty());
    }

    /// Σ v-components = q l and Σ θ-components = 0 (up to round-off 1e-12).
    #[test]
    fn uniform_load_resultant() {
        let (q, l) = (3.5, 0.7);
        let f = uniform_load(q, l);
        assert!((f[0] + f[2] - q * l).abs() < 1e-12);
        // Moment about the left node: ∫ q s ds = q l²/2 = f₃ l + f₂ + f₄.
        assert!((f[2] * l + f[1] + f[3] - q * l * l / 2.0).abs() < 1e-12);
        let mesh = BeamMesh {
            length: 2.0,
            elements: 7,
        };
        let fv = load_vector(&mesh, q, 0.0);
        let total: f64 = fv.iter().step_by(2).sum();
        assert!((total - q * mesh.length).abs() < 1e-12, "{total}");
        let rot: f64 = fv.iter().skip(1).step_by(2).sum();
        assert!(rot.abs() < 1e-12, "{rot}");
        // x0 ≤ 0 or NaN load the whole beam; x0 ≥ L gives nothing.
        assert_eq!(load_vector(&mesh, q, -1.0), fv);
        assert_eq!(load_vector(&mesh, q, f64::NAN), fv);
        assert!(load_vector(&mesh, q, 2.5).iter().all(|&v| v == 0.0));
    }

    /// A partial load on [x0, L], x0 inside an element: resultant force
    /// q(L − x0) and moment about x = 0, Σ(f_v x + f_θ) = q(L² − x0²)/2, both
    /// exact for the consistent load (rigid motions are in the FE space), to
    /// 1e-12; x0 on a node reproduces whole-element loads.
    #[test]
    fn load_vector_partial() {
        let mesh = BeamMesh {
            length: 3.0,
            elements: 10,
        };
        let (q, x0) = (-2.0, 1.13);
        let f = load_vector(&mesh, q, x0);
        let force: f64 = f.iter().step_by(2).sum();
        let moment: f64 = (0..=mesh.elements)
            .map(|n| f[2 * n] * mesh.node_x(n) + f[2 * n + 1])
            .sum();
        assert!((force - q * (mesh.length - x0)).abs() < 1e-12, "{force}");
        let m_exact = q * (mesh.length.powi(2) - x0 * x0) / 2.0;
        assert!((moment - m_exact).abs() < 1e-12, "{moment} vs {m_exact}");
        // Nothing on the nodes strictly left of x0's element.
        assert!(f[..2 * 3].iter().all(|&v| v == 0.0));
        // x0 at node 4: elements 4.. get uniform_load exactly.
        let g = load_vector(&mesh, q, mesh.node_x(4));
        let mut h = vec![0.0; mesh.dofs()];
        let ue = uniform_load(q, mesh.element_length());
        for e in 4..mesh.elements {
            for i in 0..4 {
                h[2 * e + i] += ue[i];
            }
        }
        for (a, b) in g.iter().zip(&h) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    /// Element matrices symmetric; the assembled matrix equals an independent
    /// dense assembly (1e-9 relative), rigid motions lie in the kernel of the
    /// unbonded stiffness, scales/missing entries behave as documented.
    #[test]
    fn assembly_symmetry_and_consistency() {
        let l = 0.3;
        for m in [
            stiffness(2.0, l),
            consistent_mass(3.0, l),
            foundation(5.0, l),
        ] {
            for (i, row) in m.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    assert_eq!(v, m[j][i]);
                }
            }
        }
        let mesh = BeamMesh {
            length: 1.5,
            elements: 5,
        };
        let (ej, rho_a, k, cm) = (2.0, 3.0, 50.0, 7.0);
        let scale = [1.0, 0.0, 0.5, 1.0]; // element 4 missing → unbonded
        let a = assemble(&mesh, ej, rho_a, k, &scale, cm);
        let n = mesh.dofs();
        let mut d = vec![vec![0.0; n]; n];
        let (ke, fe, me) = (
            stiffness(ej, l),
            foundation(k, l),
            consistent_mass(rho_a, l),
        );
        for e in 0..mesh.elements {
            let s = scale.get(e).copied().unwrap_or(0.0);
            for i in 0..4 {
                for j in 0..4 {
                    d[2 * e + i][2 * e + j] += ke[i][j] + s * fe[i][j] + cm * me[i][j];
                }
            }
        }
        let ad = dense(&a);
        let norm = d.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            for j in 0..n {
                assert!((ad[i][j] - d[i][j]).abs() <= 1e-9 * norm, "({i},{j})");
                assert_eq!(ad[i][j], ad[j][i]);
            }
        }
        // Pattern independent of the scales and of c_M.
        let b = assemble(&mesh, ej, rho_a, k, &[], 0.0);
        assert!(a.same_pattern(&b));
        // Rigid motions v = a + b x (θ = b) are in the kernel of K_beam alone.
        let mut r = vec![0.0; n];
        for node in 0..=mesh.elements {
            r[2 * node] = 0.4 + 1.7 * mesh.node_x(node);
            r[2 * node + 1] = 1.7;
        }
        let mut y = vec![0.0; n];
        b.mul_vec(&r, &mut y);
        let ymax = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(ymax <= 1e-12 * norm, "{ymax}");
        // Mass matrix: rᵀ M r for unit translation = ρA L.
        let mm = mass_matrix(&mesh, rho_a);
        let one: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { 0.0 }).collect();
        mm.mul_vec(&one, &mut y);
        let mass: f64 = one.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!((mass - rho_a * mesh.length).abs() < 1e-12, "{mass}");
    }

    /// Shape functions: partition of unity, nodal values/slopes, and
    /// curvature of an exact cubic reproduced (1e-12).
    #[test]
    fn hermite_interpolation() {
        let l = 0.4;
        let (n0, _) = hermite(0.0, l);
        assert_eq!(n0, [1.0, 0.0, 0.0, 0.0]);
        let (n1, _) = hermite(l, l);
        for (a, b) in n1.iter().zip([0.0, 0.0, 1.0, 0.0]) {
            assert!((a - b).abs() < 1e-15);
        }
        // v = x³ − 2x on [0, l]: v'' = 6x.
        let v = |x: f64| x * x * x - 2.0 * x;
        let dv = |x: f64| 3.0 * x * x - 2.0;
        let u = [v(0.0), dv(0.0), v(l), dv(l)];
        for s in [0.0, 0.1, 0.25, 0.4] {
            let (n, d2) = hermite(s, l);
            let vi: f64 = (0..4).map(|i| n[i] * u[i]).sum();
            let ci: f64 = (0..4).map(|i| d2[i] * u[i]).sum();
            assert!((vi - v(s)).abs() < 1e-12);
            assert!((ci - 6.0 * s).abs() < 1e-12);
        }
    }

    #[test]
    fn mesh_geometry() {
        let mesh = BeamMesh {
            length: 2.0,
            elements: 8,
        };
        assert_eq!(mesh.dofs(), 18);
        assert!((mesh.element_length() - 0.25).abs() < 1e-15);
        assert!((mesh.node_x(8) - 2.0).abs() < 1e-15);
        let empty = BeamMesh {
            length: 1.0,
            elements: 0,
        };
        assert_eq!(empty.dofs(), 2);
        assert!(load_vector(&empty, 1.0, 0.0).iter().all(|&v| v == 0.0));
    }
}
