//! Assembly of the Biot u–p system on the [`Mesh`] and the solve of one time
//! step in symmetric quasi-definite form (PHYSICS.md §2 "facts", L4; §3 G1–G3):
//!
//! ```text
//! [ αM + K + K_c     −σ Q̃          ] [u ]   [ f_u − M z                       ]
//! [   −σ Q̃ᵀ       −σ²γ (H + H_c)  ] [p̂] = [ σ (−γ f_p + γ Q̃ᵀ w)             ]
//! ```
//!
//! with p = σ p̂ (σ = the shear modulus: scales the pressure block so that its
//! pivots are not lost against the elastic ones), Q̃ = Q + F (F: crack-face
//! coupling, [`super::interface::face_coupling`]), K_c the cohesive secant
//! springs and H_c the crack lubrication on the crack line;
//! * quasi-static, backward Euler: α = 0, γ = Δt, w = −uₙ/Δt, z = 0;
//! * dynamic, GN22: α = 2/(β₂Δt²), γ = β₂Δt/(2β₁), w = ȧ̂_u, z = ä̂_u (G2);
//!
//! exactly the lattice's form. Prescribed displacements and pressures are
//! eliminated (their columns moved to the right-hand side). The matrix
//! without K_c, H_c is kept per DOF map; K_c and H_c are added into its values
//! (their positions are in the pattern: diagonals, and neighbouring crack-line
//! corners share an element), and the LDLᵀ is refactored numerically with the
//! symbolic analysis kept ([`StepSolver::solve`]). Since K_c and H_c live on
//! the crack line only, the KGD runs instead condense the matrix onto the
//! crack path once ([`CrackSystem`], [`StepSolver::solve_condensed`]): the
//! same solution to rounding, without any sparse refactorization.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use crate::numerics::sparse::{FactorError, InterfaceSchur, LdltFactor, SymMatrix, TripletBuilder};

use super::continuum;
use super::interface;
use super::mesh::Mesh;

/// Sparse entries (row, column, value) in raw numbering, duplicates merged.
pub type Entries = Vec<(usize, usize, f64)>;

fn merge(mut e: Entries) -> Entries {
    e.sort_by_key(|x| (x.0, x.1));
    let mut out: Entries = Vec::with_capacity(e.len() / 2);
    for (i, j, v) in e {
        match out.last_mut() {
            Some(l) if l.0 == i && l.1 == j => l.2 += v,
            _ => out.push((i, j, v)),
        }
    }
    out
}

/// y += A x for entries A.
pub fn mul_add(a: &Entries, x: &[f64], y: &mut [f64]) {
    for &(i, j, v) in a {
        y[i] += v * x[j];
    }
}

/// y += A x for entries A, skipped when x is zero (the prescribed values
/// and predictors of most steps; adding v·0 changes no value of y).
fn mul_add_nonzero(a: &Entries, x: &[f64], y: &mut [f64]) {
    if x.iter().any(|&v| v != 0.0) {
        mul_add(a, x, y);
    }
}

/// y += Aᵀ x for entries A.
pub fn mul_t_add(a: &Entries, x: &[f64], y: &mut [f64]) {
    for &(i, j, v) in a {
        y[j] += v * x[i];
    }
}

/// Material of the saturated medium (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Drained shear modulus G (Pa).
    pub shear: f64,
    /// Drained Poisson ratio ν.
    pub nu: f64,
    /// Mobility k/μ (m²/(Pa·s)).
    pub mobility: f64,
    /// Mixture density ρ (kg/m³).
    pub density: f64,
}

/// The assembled raw matrices of the continuum.
#[derive(Debug, Clone)]
pub struct Biot {
    /// The mesh.
    pub mesh: Mesh,
    /// The material.
    pub mat: Material,
    /// Stiffness K (raw u × u).
    pub k: Entries,
    /// Consistent mass M (raw u × u).
    pub m: Entries,
    /// Coupling Q̃ = Q + F (raw u × p).
    pub q: Entries,
    /// Darcy flow H (p × p).
    pub h: Entries,
}

impl Biot {
    /// Assemble K, M, Q̃, H; `face` adds the crack-face coupling F on the whole line y = 0.
    pub fn new(mesh: Mesh, mat: Material, face: bool) -> Self {
        let (mut k, mut m, mut q, mut h) = (
            Entries::new(),
            Entries::new(),
            Entries::new(),
            Entries::new(),
        );
        for ey in 0..mesh.ney {
            for ex in 0..mesh.nex {
                let (hx, hy) = mesh.element_size(ex, ey);
                let nodes = mesh.element_nodes(ex, ey);
                let pn = mesh.element_p_nodes(ex, ey);
                let dof = |l: usize| 2 * nodes[l / 2] + l % 2;
                let ke = continuum::stiffness(hx, hy, mat.shear, mat.nu);
                for i in 0..18 {
                    for j in 0..18 {
                        k.push((dof(i), dof(j), ke[i][j]));
                    }
                }
                let me = continuum::mass(hx, hy, mat.density);
                for a in 0..9 {
                    for b in 0..9 {
                        for d in 0..2 {
                            m.push((2 * nodes[a] + d, 2 * nodes[b] + d, me[a][b]));
                        }
                    }
                }
                let qe = continuum::coupling(hx, hy);
                for i in 0..18 {
                    for kk in 0..4 {
                        q.push((dof(i), pn[kk], qe[i][kk]));
                    }
                }
                let he = continuum::flow(hx, hy, mat.mobility);
                for a in 0..4 {
                    for b in 0..4 {
                        h.push((pn[a], pn[b], he[a][b]));
                    }
                }
            }
        }
        if face {
            for ex in 0..mesh.nex {
                let fe = interface::face_coupling(mesh.xs[ex + 1] - mesh.xs[ex]);
                for a in 0..3 {
                    for kk in 0..2 {
                        q.push((2 * mesh.node(2 * ex + a, 0) + 1, ex + kk, fe[a][kk]));
                    }
                }
            }
        }
        Self {
            mesh,
            mat,
            k: merge(k),
            m: merge(m),
            q: merge(q),
            h: merge(h),
        }
    }

    /// Effective stress σ′ (xx, yy, xy) at (ξ, η) of element (ex, ey).
    pub fn stress(&self, u: &[f64], ex: usize, ey: usize, xi: f64, eta: f64) -> [f64; 3] {
        let (hx, hy) = self.mesh.element_size(ex, ey);
        let nodes = self.mesh.element_nodes(ex, ey);
        let mut ue = [0.0; 18];
        for a in 0..9 {
            ue[2 * a] = u[2 * nodes[a]];
            ue[2 * a + 1] = u[2 * nodes[a] + 1];
        }
        continuum::effective_stress(hx, hy, self.mat.shear, self.mat.nu, xi, eta, &ue)
    }

    /// Effective stress at grid column i of the crack line (averaged over the adjacent bottom elements).
    pub fn crack_line_stress(&self, u: &[f64], i: usize) -> [f64; 3] {
        let mut acc = [0.0; 3];
        let mut n = 0.0;
        let nex = self.mesh.nex;
        let mut add = |ex: usize, xi: f64| {
            let s = self.stress(u, ex, 0, xi, -1.0);
            for r in 0..3 {
                acc[r] += s[r];
            }
            n += 1.0;
        };
        if i % 2 == 1 {
            add(i / 2, 0.0);
        } else {
            if i / 2 > 0 {
                add(i / 2 - 1, 1.0);
            }
            if i / 2 < nex {
                add(i / 2, -1.0);
            }
        }
        acc.map(|a| a / n)
    }

    /// Nodal averages of the effective stress over all elements (for field output).
    pub fn nodal_stress(&self, u: &[f64]) -> Vec<[f64; 3]> {
        let mesh = &self.mesh;
        let mut acc = vec![[0.0; 3]; mesh.nodes()];
        let mut cnt = vec![0.0; mesh.nodes()];
        for ey in 0..mesh.ney {
            for ex in 0..mesh.nex {
                let nodes = mesh.element_nodes(ex, ey);
                for (a, p) in crate::numerics::shape::Q9_NODES.iter().enumerate() {
                    let s = self.stress(u, ex, ey, p[0], p[1]);
                    for r in 0..3 {
                        acc[nodes[a]][r] += s[r];
                    }
                    cnt[nodes[a]] += 1.0;
                }
            }
        }
        acc.iter()
            .zip(&cnt)
            .map(|(s, c)| s.map(|x| x / c))
            .collect()
    }
}

/// Map of free unknowns: displacement DOFs first, then pressure nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Dofs {
    /// Free index of each raw displacement DOF (`None`: prescribed).
    pub u: Vec<Option<usize>>,
    /// Free index of each pressure node (`None`: prescribed).
    pub p: Vec<Option<usize>>,
    /// Number of free displacement unknowns.
    pub n_u: usize,
    /// Total number of free unknowns.
    pub n: usize,
}

impl Dofs {
    /// From the prescribed masks.
    pub fn new(u_fixed: &[bool], p_fixed: &[bool]) -> Self {
        // Free entries are numbered consecutively from `*next`, prescribed ones get None.
        fn number(fixed: &[bool], next: &mut usize) -> Vec<Option<usize>> {
            fixed
                .iter()
                .map(|&f| {
                    (!f).then(|| {
                        *next += 1;
                        *next - 1
                    })
                })
                .collect()
        }
        let mut n = 0;
        let u = number(u_fixed, &mut n);
        let n_u = n;
        let p = number(p_fixed, &mut n);
        Self { u, p, n_u, n }
    }
}

/// What one solve needs besides the matrices (raw numbering, full-length vectors).
pub struct StepInput<'a> {
    /// External forces on the displacement DOFs.
    pub f_u: &'a [f64],
    /// External fluxes on the pressure nodes (injection positive).
    pub f_p: &'a [f64],
    /// Acceleration predictor ä̂ (zeros in quasi-statics).
    pub z: &'a [f64],
    /// Rate term: −uₙ/Δt (backward Euler) or ȧ̂ (GN22).
    pub w: &'a [f64],
    /// Values of the prescribed displacements (other entries ignored).
    pub u_presc: &'a [f64],
    /// Values of the prescribed pressures (other entries ignored).
    pub p_presc: &'a [f64],
    /// Extra diagonal springs (raw u DOF, stiffness ≥ 0): cohesive secants.
    pub springs: &'a [(usize, f64)],
    /// Extra p × p entries (both triangles listed): crack lubrication.
    pub crack_flow: &'a Entries,
}

/// The step matrix for one DOF map and (α, γ), with its factorization.
pub struct StepSolver {
    /// The DOF map.
    pub dofs: Dofs,
    alpha: f64,
    gamma: f64,
    scale: f64,
    base: Option<SymMatrix>,
    factor: Option<LdltFactor>,
}

/// Right-hand side of one solve in raw numbering (module docs): the
/// displacement rows r_u, the scaled pressure rows r_p, and the prescribed
/// values ū, p̄ (zero at free DOFs).
struct Rhs {
    ru: Vec<f64>,
    rp: Vec<f64>,
    ubar: Vec<f64>,
    pbar: Vec<f64>,
}

impl StepSolver {
    /// Build the matrix without springs and crack flow.
    pub fn new(sys: &Biot, dofs: Dofs, alpha: f64, gamma: f64) -> Self {
        let base = Some(step_matrix(sys, &dofs, alpha, gamma));
        Self {
            dofs,
            alpha,
            gamma,
            scale: sys.mat.shear,
            base,
            factor: None,
        }
    }

    /// The right-hand side and the reactions of a step for this DOF map
    /// only, without a matrix of its own: its solves go through a
    /// [`CrackSystem`] ([`StepSolver::solve_condensed`]).
    pub fn without_matrix(sys: &Biot, dofs: Dofs, alpha: f64, gamma: f64) -> Self {
        Self {
            dofs,
            alpha,
            gamma,
            scale: sys.mat.shear,
            base: None,
            factor: None,
        }
    }

    /// Solve one step (or one iteration of the nonlinear loop): full raw (u, p).
    pub fn solve(
        &mut self,
        sys: &Biot,
        inp: &StepInput,
    ) -> Result<(Vec<f64>, Vec<f64>), FactorError> {
        let d = &self.dofs;
        let (s, g) = (self.scale, self.gamma);
        // Matrix: base + springs + crack flow.
        let mut a = self
            .base
            .clone()
            .ok_or_else(|| FactorError::Pattern("this step solver has no matrix".into()))?;
        for &(dof, k) in inp.springs {
            if let Some(i) = d.u[dof] {
                let idx = a
                    .index_of(i, i)
                    .ok_or_else(|| FactorError::Pattern("spring".into()))?;
                a.values_mut()[idx] += k;
            }
        }
        for &(k, l, v) in inp.crack_flow {
            if let (Some(i), Some(j)) = (d.p[k], d.p[l])
                && i <= j
            {
                let idx = a
                    .index_of(i, j)
                    .ok_or_else(|| FactorError::Pattern("crack flow outside the pattern".into()))?;
                a.values_mut()[idx] += -s * s * g * v;
            }
        }
        match &mut self.factor {
            Some(f) => f.refactor(&a)?,
            None => {
                let mut signs = vec![1i8; d.n];
                signs[d.n_u..].iter_mut().for_each(|x| *x = -1);
                self.factor = Some(LdltFactor::new(&a, Some(signs))?);
            }
        }
        let rhs = self.rhs(sys, inp);
        let mut x = gather(&self.dofs, &rhs);
        if let Some(f) = &self.factor {
            f.solve_in_place(&mut x);
        }
        self.scatter(&self.dofs, &rhs, &x)
    }

    /// [`StepSolver::solve`] through the condensed crack-line system `c`
    /// (built for the same α, γ, with every crack-path DOF free): the DOFs
    /// of the path this map prescribes (the intact ligament, u_y = 0) are
    /// held at zero, the springs and the crack flow enter as its Δ.
    pub fn solve_condensed(
        &self,
        sys: &Biot,
        inp: &StepInput,
        c: &mut CrackSystem,
    ) -> Result<(Vec<f64>, Vec<f64>), FactorError> {
        let (s, g) = (self.scale, self.gamma);
        let rhs = self.rhs(sys, inp);
        let active = c.active(&self.dofs, &rhs)?;
        let mut delta = Vec::with_capacity(inp.springs.len() + inp.crack_flow.len());
        for &(dof, k) in inp.springs {
            if self.dofs.u[dof].is_some() {
                let i = c.u_position(dof)?;
                delta.push((i, i, k));
            }
        }
        for &(k, l, v) in inp.crack_flow {
            if let (Some(_), Some(_)) = (self.dofs.p[k], self.dofs.p[l]) {
                delta.push((c.p_position(k)?, c.p_position(l)?, -s * s * g * v));
            }
        }
        let mut x = gather(&c.pattern, &rhs);
        c.schur.solve_in_place(&active, &delta, &mut x)?;
        // x is in the pattern's numbering; read it back through that map.
        self.scatter(&c.pattern, &rhs, &x)
    }

    /// The right-hand side of the module docs, in raw numbering.
    fn rhs(&self, sys: &Biot, inp: &StepInput) -> Rhs {
        let d = &self.dofs;
        let (nu_raw, np_raw) = (d.u.len(), d.p.len());
        let (s, g) = (self.scale, self.gamma);
        let ubar: Vec<f64> = (0..nu_raw)
            .map(|i| {
                if d.u[i].is_none() {
                    inp.u_presc[i]
                } else {
                    0.0
                }
            })
            .collect();
        let pbar: Vec<f64> = (0..np_raw)
            .map(|k| {
                if d.p[k].is_none() {
                    inp.p_presc[k]
                } else {
                    0.0
                }
            })
            .collect();
        let mut ru = inp.f_u.to_vec();
        let mut mz = vec![0.0; nu_raw];
        let mut tmp: Vec<f64> = inp.z.to_vec();
        if self.alpha != 0.0 {
            for (t, ub) in tmp.iter_mut().zip(&ubar) {
                *t += self.alpha * ub;
            }
        }
        mul_add_nonzero(&sys.m, &tmp, &mut mz);
        let mut ku = vec![0.0; nu_raw];
        mul_add_nonzero(&sys.k, &ubar, &mut ku);
        for &(dof, k) in inp.springs {
            ku[dof] += k * ubar[dof];
        }
        mul_add_nonzero(&sys.q, &pbar, &mut ru);
        for i in 0..nu_raw {
            ru[i] -= mz[i] + ku[i];
        }
        let mut rp: Vec<f64> = inp.f_p.iter().map(|f| -g * f).collect();
        let wu: Vec<f64> = inp.w.iter().zip(&ubar).map(|(w, ub)| g * w + ub).collect();
        mul_t_add(&sys.q, &wu, &mut rp);
        let mut hp = vec![0.0; np_raw];
        mul_add_nonzero(&sys.h, &pbar, &mut hp);
        mul_add_nonzero(inp.crack_flow, &pbar, &mut hp);
        for k in 0..np_raw {
            rp[k] = s * (rp[k] + g * hp[k]);
        }
        Rhs { ru, rp, ubar, pbar }
    }

    /// Raw (u, p) from the solution `x` in the numbering of `map`: free
    /// entries from x (p unscaled), prescribed ones from this map's ū, p̄.
    fn scatter(
        &self,
        map: &Dofs,
        rhs: &Rhs,
        x: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), FactorError> {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FactorError::NonFinite(format!(
                "unknown {i} of the solution"
            )));
        }
        let d = &self.dofs;
        let u = (0..d.u.len())
            .map(|i| match (d.u[i], map.u[i]) {
                (Some(_), Some(f)) => x[f],
                _ => rhs.ubar[i],
            })
            .collect();
        let p = (0..d.p.len())
            .map(|k| match (d.p[k], map.p[k]) {
                (Some(_), Some(f)) => self.scale * x[f],
                _ => rhs.pbar[k],
            })
            .collect();
        Ok((u, p))
    }

    /// Residual forces r = K u + αM u + M z − Q̃ p − f_u + springs·u on every raw
    /// displacement DOF: at a prescribed DOF, the reaction the constraint exerts.
    pub fn reactions(&self, sys: &Biot, inp: &StepInput, u: &[f64], p: &[f64]) -> Vec<f64> {
        let n = u.len();
        let mut r = vec![0.0; n];
        mul_add(&sys.k, u, &mut r);
        let mut acc: Vec<f64> = inp.z.to_vec();
        if self.alpha != 0.0 {
            for (a, ui) in acc.iter_mut().zip(u) {
                *a += self.alpha * ui;
            }
        }
        mul_add(&sys.m, &acc, &mut r);
        let mut qp = vec![0.0; n];
        mul_add(&sys.q, p, &mut qp);
        for &(dof, k) in inp.springs {
            r[dof] += k * u[dof];
        }
        for i in 0..n {
            r[i] -= qp[i] + inp.f_u[i];
        }
        r
    }
}

/// The step matrix without springs and crack flow for a DOF map (module docs).
fn step_matrix(sys: &Biot, dofs: &Dofs, alpha: f64, gamma: f64) -> SymMatrix {
    let scale = sys.mat.shear;
    let mut b = TripletBuilder::with_capacity(dofs.n, sys.k.len() + 2 * sys.q.len() + sys.h.len());
    for &(i, j, v) in &sys.k {
        if let (Some(a), Some(c)) = (dofs.u[i], dofs.u[j]) {
            b.add(a, c, v);
        }
    }
    if alpha != 0.0 {
        for &(i, j, v) in &sys.m {
            if let (Some(a), Some(c)) = (dofs.u[i], dofs.u[j]) {
                b.add(a, c, alpha * v);
            }
        }
    }
    for &(i, k, v) in &sys.q {
        if let (Some(a), Some(c)) = (dofs.u[i], dofs.p[k]) {
            b.add_sym(a, c, -scale * v);
        }
    }
    for &(k, l, v) in &sys.h {
        if let (Some(a), Some(c)) = (dofs.p[k], dofs.p[l]) {
            b.add(a, c, -scale * scale * gamma * v);
        }
    }
    b.build()
}

/// The right-hand side in the free numbering of `map` (displacements first, then pressures).
fn gather(map: &Dofs, rhs: &Rhs) -> Vec<f64> {
    let mut x = vec![0.0; map.n];
    for (i, f) in map.u.iter().enumerate() {
        if let Some(f) = f {
            x[*f] = rhs.ru[i];
        }
    }
    for (k, f) in map.p.iter().enumerate() {
        if let Some(f) = f {
            x[*f] = rhs.rp[k];
        }
    }
    x
}

/// The step matrix of a crack path, condensed onto the crack line
/// ([`InterfaceSchur`]): with every DOF of the path free (the pattern), the
/// continuum block A_RR, which the cohesive springs and the crack flow
/// never touch, is factored once; a release of a ligament node only
/// activates one more interface DOF, so nothing is refactored when the
/// crack advances, and every iteration of the crack loop costs one dense
/// LDLᵀ of the crack-line system and one or two sparse solves.
pub struct CrackSystem {
    /// DOF map with every interface DOF free.
    pattern: Dofs,
    /// Interface position of each raw u DOF and each pressure node (`None`: not on the interface).
    pos_u: Vec<Option<usize>>,
    pos_p: Vec<Option<usize>>,
    schur: InterfaceSchur,
}

impl CrackSystem {
    /// Condense the step matrix of `pattern` for (α, γ) onto the raw
    /// displacement DOFs `u_line` and the pressure nodes `p_line`, all free
    /// in `pattern`. The dense pivots are taken pressures first: the
    /// crack-line pressures (negative pivots) are then eliminated before
    /// the openings, so the sign check of the displacement pivots is
    /// Sylvester's inertia condition of the whole step matrix (n_u positive,
    /// n_p negative eigenvalues: In(A) = In(A_RR) + In(S)), the stiffness
    /// the softening springs are checked against being the undrained one.
    pub fn new(
        sys: &Biot,
        pattern: Dofs,
        u_line: &[usize],
        p_line: &[usize],
        alpha: f64,
        gamma: f64,
    ) -> Result<Self, FactorError> {
        let a = step_matrix(sys, &pattern, alpha, gamma);
        let mut signs = vec![1i8; pattern.n];
        signs[pattern.n_u..].iter_mut().for_each(|x| *x = -1);
        let mut pos_u = vec![None; pattern.u.len()];
        let mut pos_p = vec![None; pattern.p.len()];
        let mut interface = Vec::with_capacity(u_line.len() + p_line.len());
        let missing = |what: &str, i: usize| {
            FactorError::Pattern(format!("crack-line {what} {i} is not free in the pattern"))
        };
        for &k in p_line {
            let f = pattern
                .p
                .get(k)
                .copied()
                .flatten()
                .ok_or_else(|| missing("pressure node", k))?;
            pos_p[k] = Some(interface.len());
            interface.push(f);
        }
        for &i in u_line {
            let f = pattern
                .u
                .get(i)
                .copied()
                .flatten()
                .ok_or_else(|| missing("DOF", i))?;
            pos_u[i] = Some(interface.len());
            interface.push(f);
        }
        let schur = InterfaceSchur::new(&a, &signs, &interface)?;
        Ok(Self {
            pattern,
            pos_u,
            pos_p,
            schur,
        })
    }

    /// Number of crack-line unknowns.
    pub fn interface_len(&self) -> usize {
        self.schur.interface_len()
    }

    /// The condensation behind it (counts, cost-model numbers).
    pub fn schur(&self) -> &InterfaceSchur {
        &self.schur
    }

    fn u_position(&self, dof: usize) -> Result<usize, FactorError> {
        self.pos_u[dof]
            .ok_or_else(|| FactorError::Pattern(format!("spring on DOF {dof} off the crack line")))
    }

    fn p_position(&self, k: usize) -> Result<usize, FactorError> {
        self.pos_p[k].ok_or_else(|| {
            FactorError::Pattern(format!(
                "crack flow at pressure node {k} off the crack line"
            ))
        })
    }

    /// Which interface unknowns `dofs` leaves free. `dofs` must differ
    /// from the pattern only by prescribing interface unknowns, and only at zero.
    fn active(&self, dofs: &Dofs, rhs: &Rhs) -> Result<Vec<bool>, FactorError> {
        let mut active = vec![true; self.interface_len()];
        for (i, (&cur, &pat)) in dofs.u.iter().zip(&self.pattern.u).enumerate() {
            match (cur, pat) {
                (Some(_), Some(_)) | (None, None) => {}
                (None, Some(_)) if self.pos_u[i].is_some() && rhs.ubar[i] == 0.0 => {
                    active[self.pos_u[i].expect("checked")] = false;
                }
                _ => {
                    return Err(FactorError::Pattern(format!(
                        "DOF {i}: the condensed system holds only crack-line DOFs at zero"
                    )));
                }
            }
        }
        for (k, (&cur, &pat)) in dofs.p.iter().zip(&self.pattern.p).enumerate() {
            match (cur, pat) {
                (Some(_), Some(_)) | (None, None) => {}
                (None, Some(_)) if self.pos_p[k].is_some() && rhs.pbar[k] == 0.0 => {
                    active[self.pos_p[k].expect("checked")] = false;
                }
                _ => {
                    return Err(FactorError::Pattern(format!(
                        "pressure node {k}: the condensed system holds only crack-line unknowns at zero"
                    )));
                }
            }
        }
        Ok(active)
    }
}

#[cfg(test)]
mod tests {
    use super::super::mesh::{Grading, Mesh};
    use super::*;

    /// The condensed crack-path system gives the direct solution (to
    /// rounding) for a half-released path: cohesive springs of both signs
    /// on the released openings, crack flow on the crack-line pressures, the
    /// rest of the path held closed; and it reports a softening spring that
    /// breaks the step matrix's inertia as the direct LDLᵀ does.
    #[test]
    fn condensed_crack_system_matches_the_direct_solve() {
        let mesh = Mesh::new(&Grading::uniform(2.0, 10), &Grading::uniform(1.0, 5));
        let mat = Material {
            shear: 1e9,
            nu: 0.2,
            mobility: 1e-12,
            density: 2000.0,
        };
        let sys = Biot::new(mesh.clone(), mat, true);
        let (i_notch, i_end) = (2, 16);
        let fixed = |tip: usize| {
            let mut f = vec![false; mesh.u_dofs()];
            for j in 0..mesh.gy {
                for i in 0..mesh.gx {
                    let n = mesh.node(i, j);
                    f[2 * n] |= i == 0 || i + 1 == mesh.gx || j + 1 == mesh.gy;
                    f[2 * n + 1] |= i + 1 == mesh.gx || j + 1 == mesh.gy || (j == 0 && i >= tip);
                }
            }
            f
        };
        let p_fixed: Vec<bool> = (0..mesh.p_nodes())
            .map(|k| k % (mesh.nex + 1) == mesh.nex)
            .collect();
        let (alpha, gamma) = (0.0, 0.1);
        let pattern = Dofs::new(&fixed(i_end), &p_fixed);
        let u_line: Vec<usize> = (i_notch..i_end).map(|i| 2 * mesh.node(i, 0) + 1).collect();
        let p_line: Vec<usize> = (0..=i_end / 2).collect();
        let mut c = CrackSystem::new(&sys, pattern, &u_line, &p_line, alpha, gamma).unwrap();
        let tip = 9;
        let dofs = Dofs::new(&fixed(tip), &p_fixed);
        let springs: Vec<(usize, f64)> = (i_notch..tip)
            .map(|i| (2 * mesh.node(i, 0) + 1, if i % 3 == 0 { -2e8 } else { 5e8 }))
            .collect();
        let mut flow = Entries::new();
        for ex in 0..tip / 2 {
            let h = 1e-9 * (ex + 1) as f64;
            for (a, b, v) in [(0, 0, h), (0, 1, -h), (1, 0, -h), (1, 1, h)] {
                flow.push((ex + a, ex + b, v));
            }
        }
        let (nu, np) = (mesh.u_dofs(), mesh.p_nodes());
        let mut f_u = vec![0.0; nu];
        for &(d, _) in &springs {
            f_u[d] = 1e4;
        }
        let mut f_p = vec![0.0; np];
        f_p[0] = 1e-5;
        let w: Vec<f64> = (0..nu).map(|i| 1e-6 * (i % 7) as f64).collect();
        let zeros_u = vec![0.0; nu];
        let zeros_p = vec![0.0; np];
        let inp = StepInput {
            f_u: &f_u,
            f_p: &f_p,
            z: &zeros_u,
            w: &w,
            u_presc: &zeros_u,
            p_presc: &zeros_p,
            springs: &springs,
            crack_flow: &flow,
        };
        let mut direct = StepSolver::new(&sys, dofs.clone(), alpha, gamma);
        let (u0, p0) = direct.solve(&sys, &inp).unwrap();
        let light = StepSolver::without_matrix(&sys, dofs, alpha, gamma);
        let (u1, p1) = light.solve_condensed(&sys, &inp, &mut c).unwrap();
        let rel = |a: &[f64], b: &[f64]| {
            let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            a.iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
                / scale
        };
        assert!(rel(&u0, &u1) < 1e-10, "u differs by {:e}", rel(&u0, &u1));
        assert!(rel(&p0, &p1) < 1e-10, "p differs by {:e}", rel(&p0, &p1));
        // The ligament stays closed in both.
        for i in tip..i_end {
            assert_eq!(u1[2 * mesh.node(i, 0) + 1], 0.0);
        }
        // A softening spring far beyond the medium's stiffness: both paths refuse it.
        let mut soft = springs.clone();
        soft[3].1 = -1e13;
        let inp = StepInput {
            springs: &soft,
            ..inp
        };
        let e0 = direct.solve(&sys, &inp).unwrap_err();
        let e1 = light.solve_condensed(&sys, &inp, &mut c).unwrap_err();
        for e in [&e0, &e1] {
            assert!(
                matches!(
                    e,
                    FactorError::WrongInertia { .. } | FactorError::Singular { .. }
                ),
                "{e}"
            );
        }
    }
}
