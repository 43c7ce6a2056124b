//! The plane-strain Biot u–p continuum on a P2 triangle mesh of a cracked
//! rectangle: Taylor–Hood P2/P1 (displacement on all six nodes, pore
//! pressure on the three corners; inf–sup stable, the triangle analogue of
//! the cohesive FEM's Q9/Q4, [`crate::solvers::cohesive::continuum`]).
//!
//! Balance laws (PHYSICS.md §2 L1–L3, §4; SI units), with Biot's coefficient
//! α and Biot modulus M (1/M = 0 and α = 1: the incompressible constituents
//! of the cohesive FEM):
//!
//! ```text
//! (L1) ∇·σ = 0 (quasi-static, gravity-free),  (L2) σ = σ′ − α m p,  σ′ = D ε
//! (L3) α ∂ε_v/∂t + (1/M) ∂p/∂t + ∇·q = 0,     q = −(k/μ) ∇p
//! ```
//!
//! Discrete form (L4 with the storage term):
//!
//! ```text
//! K u − Q p = f_u,      Qᵀ u̇ + S ṗ + H p = f_p
//! K = ∫ Bᵀ D B dA        (P2 × P2, degree 2: the 3-point rule is exact)
//! Q = α ∫ Bᵀ m N_p dA    (P2′ × P1, degree 2: 3-point, exact)
//! S = ∫ N_pᵀ (1/M) N_p dA (P1 × P1, degree 2: 3-point, exact)
//! H = ∫ ∇N_pᵀ (k/μ) ∇N_p dA (constant: 3-point, exact)
//! M = ∫ ρ N_a N_b dA     (P2 × P2, degree 4: Dunavant's 6-point rule, exact)
//! ```
//!
//! with m = [1, 1, 0]ᵀ, f_u the consistent tractions and f_p the inflow
//! (fluid entering the domain). M is assembled for the GN22 dynamics of a
//! later step (PHYSICS.md §3); the quasi-static step does not use it.
//!
//! Backward Euler from (uₙ, pₙ) over Δt ≥ 0 (the cohesive FEM's
//! `system::StepSolver` with α = 0, γ = Δt, w = −uₙ/Δt, plus the storage
//! term), in symmetric quasi-definite form with p = σ p̂, σ the shear
//! modulus (so that the pressure pivots are not lost against the elastic
//! ones):
//!
//! ```text
//! [ K      −σ Q          ] [u ]   [ f_u                              ]
//! [ −σ Qᵀ  −σ² (S + ΔtH) ] [p̂] = [ σ (−Δt f_p − Qᵀ uₙ − S pₙ)      ]
//! ```
//!
//! Prescribed displacements and pressures are eliminated (their columns
//! moved to the right-hand side). Δt = 0 is the undrained re-equilibration
//! at the same time (fluid content kept node by node); it needs S > 0
//! (finite M) where pressures are free. The factor is kept while Δt does
//! not change and refactored numerically when it does.
//!
//! Boundary conditions, per side of the rectangle ([`Boundary`]): each
//! displacement component prescribed or traction-loaded, the pressure
//! prescribed (drained) or an inflow per unit length (0: impervious). A
//! node on two sides takes every prescription of both (a corner fixed in
//! x by one side and in y by the other is fixed in both); when both sides
//! prescribe the same component, the later side in the order bottom,
//! right, top, left gives its value. A side may instead tie a component of
//! all its nodes to one unknown (a rigid, frictionless plate carrying the
//! traction's resultant; Mandel's problem): their raw DOFs share one free
//! index, so their rows and columns are summed in the step matrix.
//!
//! Crack faces are traction-free and impervious: their corner nodes are
//! duplicated in the mesh, so the matrix pressure is independent on each
//! face (the crack flow that couples them comes later).
//!
//! Local DOF order of an element: 2a + d for node a, d = x, y (12); its
//! pressure DOFs are its corners 0, 1, 2. Raw numbering: 2·node + d for
//! the displacements, the corner node index for the pressures.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use super::elastic::{add_edge_traction, element_stiffness};
use crate::numerics::sparse::{FactorError, LdltFactor, SymMatrix, TripletBuilder};
use crate::numerics::tri::mesh::{Side, TriMesh};
use crate::numerics::tri::p2::{self, Triangle};
use crate::solvers::cohesive::continuum::elasticity;
use crate::solvers::cohesive::system::{Dofs, Entries, mul_add, mul_t_add};

/// The saturated medium (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoroMaterial {
    /// Drained shear modulus G (Pa).
    pub shear: f64,
    /// Drained Poisson's ratio ν.
    pub nu: f64,
    /// Biot's coefficient α (0 < α ≤ 1).
    pub biot_coefficient: f64,
    /// Biot modulus M (Pa); `f64::INFINITY` for incompressible constituents (S = 0).
    pub biot_modulus: f64,
    /// Mobility k/μ (m²/(Pa·s)).
    pub mobility: f64,
    /// Mixture density ρ (kg/m³), for the mass matrix.
    pub density: f64,
}

impl PoroMaterial {
    /// The constrained (oedometric) drained modulus λ + 2G.
    pub fn constrained_modulus(&self) -> f64 {
        let d = elasticity(self.shear, self.nu);
        d[0][0]
    }

    /// The storage coefficient 1/M.
    pub fn storage(&self) -> f64 {
        1.0 / self.biot_modulus
    }
}

/// The pore-pressure condition on a side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PressureCondition {
    /// Prescribed pressure (drained at that pressure), Pa.
    Prescribed(f64),
    /// Fluid inflow per unit length of the side (m²/s; 0: impervious).
    Inflow(f64),
}

/// The conditions on one side of the rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideCondition {
    /// Prescribed displacement per component (x, y); `None`: that component is traction-loaded.
    pub displacement: [Option<f64>; 2],
    /// Traction (x, y) on the side, Pa (acts on the components not prescribed).
    pub traction: [f64; 2],
    /// Per component: the side's nodes move together in it (a rigid,
    /// frictionless plate), loaded by the traction's resultant; ignored where
    /// the component is prescribed.
    pub rigid: [bool; 2],
    /// The pore-pressure condition.
    pub pressure: PressureCondition,
}

impl SideCondition {
    /// Traction-free and impervious.
    pub const FREE: SideCondition = SideCondition {
        displacement: [None, None],
        traction: [0.0, 0.0],
        rigid: [false, false],
        pressure: PressureCondition::Inflow(0.0),
    };
}

/// The conditions on the four sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundary {
    /// y = 0.
    pub bottom: SideCondition,
    /// x = W.
    pub right: SideCondition,
    /// y = H.
    pub top: SideCondition,
    /// x = 0.
    pub left: SideCondition,
}

impl Boundary {
    /// The condition on side `s`.
    pub fn side(&self, s: Side) -> &SideCondition {
        match s {
            Side::Bottom => &self.bottom,
            Side::Right => &self.right,
            Side::Top => &self.top,
            Side::Left => &self.left,
        }
    }
}

/// Displacements (every node) and pore pressures (corner nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct PoroState {
    /// Nodal displacements.
    pub u: Vec<[f64; 2]>,
    /// Pore pressure at the corner nodes (index = node).
    pub p: Vec<f64>,
}

impl PoroState {
    /// The zero state on `mesh` (the reference of the loads).
    pub fn zeros(mesh: &TriMesh) -> Self {
        PoroState {
            u: vec![[0.0; 2]; mesh.nodes.len()],
            p: vec![0.0; mesh.corner_count],
        }
    }

    /// The displacements as one raw vector (2·node + d).
    pub fn u_flat(&self) -> Vec<f64> {
        self.u.iter().flatten().copied().collect()
    }
}

/// Why a poro-elastic system could not be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoroError {
    /// A material constant out of its range.
    #[error("material constant {what} = {value} is out of range")]
    Material {
        /// The constant.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A time step that is negative or not finite.
    #[error("time step {0} must be a finite number ≥ 0")]
    TimeStep(f64),
    /// The step matrix could not be assembled or factored.
    #[error("poro-elastic step matrix: {0}")]
    Factor(#[from] FactorError),
    /// A state whose length does not match the mesh.
    #[error(
        "state has {nodes} nodes and {pressures} pressures, the mesh {mesh_nodes} and {mesh_corners}"
    )]
    StateSize {
        /// Nodes of the state.
        nodes: usize,
        /// Pressures of the state.
        pressures: usize,
        /// Nodes of the mesh.
        mesh_nodes: usize,
        /// Corner nodes of the mesh.
        mesh_corners: usize,
    },
}

/// Element coupling Q_e (12×3): α ∫ ∂N_a/∂x_d L_k dA, 3-point rule (degree 2, exact).
pub fn element_coupling(t: &Triangle, alpha: f64) -> [[f64; 3]; 12] {
    let mut q = [[0.0; 3]; 12];
    for (l, w) in p2::rule_degree2() {
        let (_, g) = t.p2(l);
        for a in 0..6 {
            for d in 0..2 {
                for k in 0..3 {
                    q[2 * a + d][k] += w * t.area * alpha * g[a][d] * l[k];
                }
            }
        }
    }
    q
}

/// Element storage S_e (3×3): ∫ L_i (1/M) L_j dA, 3-point rule (degree 2, exact).
pub fn element_storage(t: &Triangle, storage: f64) -> [[f64; 3]; 3] {
    let mut s = [[0.0; 3]; 3];
    for (l, w) in p2::rule_degree2() {
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += w * t.area * storage * l[i] * l[j];
            }
        }
    }
    s
}

/// Element flow H_e (3×3): ∫ ∇L_i (k/μ) ∇L_j dA (constant integrand).
pub fn element_flow(t: &Triangle, mobility: f64) -> [[f64; 3]; 3] {
    let mut h = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let g = t.grad_l[i][0] * t.grad_l[j][0] + t.grad_l[i][1] * t.grad_l[j][1];
            h[i][j] = t.area * mobility * g;
        }
    }
    h
}

/// Consistent scalar element mass (6×6): ∫ ρ N_a N_b dA, 6-point rule (degree 4, exact).
pub fn element_mass(t: &Triangle, rho: f64) -> [[f64; 6]; 6] {
    let mut m = [[0.0; 6]; 6];
    for (l, w) in p2::rule_degree4() {
        let (n, _) = p2::shape(l);
        for a in 0..6 {
            for b in 0..6 {
                m[a][b] += w * t.area * rho * n[a] * n[b];
            }
        }
    }
    m
}

/// The factored step matrix for one Δt.
struct StepFactor {
    dt: f64,
    factor: LdltFactor,
}

/// A mesh's node, corner and element counts (what [`PoroSystem::from_parts`] checks).
fn mesh_sizes(mesh: &TriMesh) -> [usize; 3] {
    [mesh.nodes.len(), mesh.corner_count, mesh.elements.len()]
}

/// A [`PoroSystem`] without its mesh ([`PoroSystem::into_parts`]): the
/// assembled matrices, loads and boundary values.
pub struct PoroParts {
    /// The node, corner and element counts of the mesh it was assembled on.
    sizes: [usize; 3],
    material: PoroMaterial,
    /// Stiffness K (raw u × u).
    stiffness: SymMatrix,
    /// Consistent mass M (raw u × u), for GN22; without entries when ρ = 0.
    mass: SymMatrix,
    /// Coupling Q (raw u × p; duplicates summed by the products).
    coupling: Entries,
    /// Storage S (p × p).
    storage: SymMatrix,
    /// Darcy flow H (p × p).
    flow: SymMatrix,
    dofs: Dofs,
    u_presc: Vec<f64>,
    p_presc: Vec<f64>,
    f_u: Vec<f64>,
    /// The factor on the side tractions (1 unless [`PoroSystem::set_traction_scale`]).
    traction_scale: f64,
    f_p: Vec<f64>,
}

/// The assembled Biot u–p system on a mesh, with its boundary conditions.
pub struct PoroSystem<'m> {
    mesh: &'m TriMesh,
    parts: PoroParts,
    factor: Option<StepFactor>,
}

fn check(what: &'static str, value: f64, ok: bool) -> Result<(), PoroError> {
    if ok {
        Ok(())
    } else {
        Err(PoroError::Material { what, value })
    }
}

/// Check the material's ranges.
fn check_material(m: &PoroMaterial) -> Result<(), PoroError> {
    check("shear", m.shear, m.shear.is_finite() && m.shear > 0.0)?;
    check("nu", m.nu, m.nu > -1.0 && m.nu < 0.5)?;
    let a = m.biot_coefficient;
    check("biot_coefficient", a, a > 0.0 && a <= 1.0)?;
    check("biot_modulus", m.biot_modulus, m.biot_modulus > 0.0)?;
    check(
        "mobility",
        m.mobility,
        m.mobility.is_finite() && m.mobility >= 0.0,
    )?;
    check(
        "density",
        m.density,
        m.density.is_finite() && m.density >= 0.0,
    )
}

impl<'m> PoroSystem<'m> {
    /// Assemble K, M, Q, S, H on `mesh` and apply `boundary`.
    pub fn new(
        mesh: &'m TriMesh,
        material: PoroMaterial,
        boundary: &Boundary,
    ) -> Result<Self, PoroError> {
        Self::with_supports(mesh, material, boundary, &[])
    }

    /// [`PoroSystem::new`] with the raw displacement DOFs `supports` (2·node + d)
    /// also held at zero: point supports that remove the rigid motions of a
    /// body loaded by self-equilibrated tractions only (they carry no reaction).
    pub fn with_supports(
        mesh: &'m TriMesh,
        material: PoroMaterial,
        boundary: &Boundary,
        supports: &[usize],
    ) -> Result<Self, PoroError> {
        check_material(&material)?;
        let (nn, nc) = (mesh.nodes.len(), mesh.corner_count);
        let d = elasticity(material.shear, material.nu);
        let ne = mesh.elements.len();
        let mut k = TripletBuilder::with_capacity(2 * nn, 144 * ne);
        let mass_entries = if material.density > 0.0 { 72 * ne } else { 0 };
        let mut m = TripletBuilder::with_capacity(2 * nn, mass_entries);
        let mut s = TripletBuilder::with_capacity(nc, 9 * ne);
        let mut h = TripletBuilder::with_capacity(nc, 9 * ne);
        let mut q = Entries::with_capacity(36 * ne);
        for (e, el) in mesh.elements.iter().enumerate() {
            let t = mesh.triangle(e);
            let dof = |i: usize| 2 * el[i / 2] + i % 2;
            let ke = element_stiffness(&t, &d);
            for i in 0..12 {
                for j in i..12 {
                    // The upper triangle, symmetrized (round-off makes K_e[i][j] ≠ K_e[j][i]).
                    k.add_sym(dof(i), dof(j), 0.5 * (ke[i][j] + ke[j][i]));
                }
            }
            // ρ = 0: M = 0, left empty (every product with it is zero).
            if material.density > 0.0 {
                let me = element_mass(&t, material.density);
                for a in 0..6 {
                    for b in a..6 {
                        for c in 0..2 {
                            m.add_sym(2 * el[a] + c, 2 * el[b] + c, me[a][b]);
                        }
                    }
                }
            }
            let qe = element_coupling(&t, material.biot_coefficient);
            for i in 0..12 {
                for kk in 0..3 {
                    q.push((dof(i), el[kk], qe[i][kk]));
                }
            }
            let se = element_storage(&t, material.storage());
            let he = element_flow(&t, material.mobility);
            for i in 0..3 {
                for j in i..3 {
                    s.add_sym(el[i], el[j], se[i][j]);
                    h.add_sym(el[i], el[j], he[i][j]);
                }
            }
        }
        // Boundary conditions (module docs), sides in the order of `Side`'s listing.
        let mut u_fixed = vec![false; 2 * nn];
        let mut p_fixed = vec![false; nc];
        let mut u_presc = vec![0.0; 2 * nn];
        let mut p_presc = vec![0.0; nc];
        let mut f_u = vec![0.0; 2 * nn];
        let mut f_p = vec![0.0; nc];
        // Raw DOFs tied into one plate per (side, component), in raw order.
        let mut plates: Vec<Vec<usize>> = Vec::new();
        for side in [Side::Bottom, Side::Right, Side::Top, Side::Left] {
            let c = boundary.side(side);
            let mut plate = [Vec::new(), Vec::new()];
            for b in mesh.boundary_edges.iter().filter(|b| b.side == side) {
                add_edge_traction(&mut f_u, mesh, b.nodes, c.traction);
                for n in b.nodes {
                    for dir in 0..2 {
                        if let Some(v) = c.displacement[dir] {
                            u_fixed[2 * n + dir] = true;
                            u_presc[2 * n + dir] = v;
                        } else if c.rigid[dir] {
                            plate[dir].push(2 * n + dir);
                        }
                    }
                }
                let (a, z) = (b.nodes[0], b.nodes[2]);
                match c.pressure {
                    PressureCondition::Prescribed(v) => {
                        for n in [a, z] {
                            p_fixed[n] = true;
                            p_presc[n] = v;
                        }
                    }
                    PressureCondition::Inflow(qn) => {
                        let (pa, pz) = (mesh.nodes[a], mesh.nodes[z]);
                        let len = ((pz[0] - pa[0]).powi(2) + (pz[1] - pa[1]).powi(2)).sqrt();
                        f_p[a] += 0.5 * qn * len;
                        f_p[z] += 0.5 * qn * len;
                    }
                }
            }
            plates.extend(plate.into_iter().filter(|p| !p.is_empty()));
        }
        for &i in supports {
            u_fixed[i] = true;
            u_presc[i] = 0.0;
        }
        // A plate's DOFs other than its first take no number of their own...
        let mut numbered = u_fixed.clone();
        for plate in &mut plates {
            plate.sort_unstable();
            plate.dedup();
            plate.retain(|&i| !u_fixed[i]);
            for &i in plate.iter().skip(1) {
                numbered[i] = true;
            }
        }
        let mut dofs = Dofs::new(&numbered, &p_fixed);
        // ... and share the first one's.
        for plate in &plates {
            if let Some(&first) = plate.first() {
                for &i in &plate[1..] {
                    dofs.u[i] = dofs.u[first];
                }
            }
        }
        Ok(PoroSystem {
            mesh,
            parts: PoroParts {
                sizes: mesh_sizes(mesh),
                material,
                stiffness: k.try_build_counted()?,
                mass: m.try_build_counted()?,
                coupling: q,
                storage: s.try_build_counted()?,
                flow: h.try_build_counted()?,
                dofs,
                u_presc,
                p_presc,
                f_u,
                traction_scale: 1.0,
                f_p,
            },
            factor: None,
        })
    }

    /// The mesh.
    pub fn mesh(&self) -> &'m TriMesh {
        self.mesh
    }

    /// The assembly without the mesh borrow (the step factor dropped), to
    /// keep across solves on the same mesh ([`PoroSystem::from_parts`]).
    pub fn into_parts(self) -> PoroParts {
        self.parts
    }

    /// The system of [`PoroSystem::into_parts`] on `mesh` again, which the
    /// caller guarantees is the mesh it was assembled on (with the same
    /// material and boundary); `None` when the mesh's node, corner or
    /// element count differs from that mesh's.
    pub fn from_parts(mesh: &'m TriMesh, parts: PoroParts) -> Option<Self> {
        (mesh_sizes(mesh) == parts.sizes).then_some(PoroSystem {
            mesh,
            parts,
            factor: None,
        })
    }

    /// Stiffness K (raw u × u).
    pub fn stiffness(&self) -> &SymMatrix {
        &self.parts.stiffness
    }

    /// Consistent mass M (raw u × u), for GN22; without entries when ρ = 0.
    pub fn mass(&self) -> &SymMatrix {
        &self.parts.mass
    }

    /// Coupling Q (raw u × p; duplicates summed by the products).
    pub fn coupling(&self) -> &Entries {
        &self.parts.coupling
    }

    /// Storage S (p × p).
    pub fn storage(&self) -> &SymMatrix {
        &self.parts.storage
    }

    /// Darcy flow H (p × p).
    pub fn flow(&self) -> &SymMatrix {
        &self.parts.flow
    }

    /// The material.
    pub fn material(&self) -> PoroMaterial {
        self.parts.material
    }

    /// Scale the sides' tractions by `scale` in the following steps (a load
    /// ramp: the boundary's tractions are per unit drive load).
    pub fn set_traction_scale(&mut self, scale: f64) {
        self.parts.traction_scale = scale;
    }

    /// True when the pressure of corner node `k` is prescribed.
    pub fn pressure_prescribed(&self, k: usize) -> bool {
        self.parts.dofs.p[k].is_none()
    }

    /// The step matrix of the module docs for Δt, factored.
    fn factor_for(&mut self, dt: f64) -> Result<&LdltFactor, PoroError> {
        if self.factor.as_ref().is_none_or(|f| f.dt != dt) {
            let a = self.step_matrix(0.0, dt)?;
            match &mut self.factor {
                Some(f) => {
                    f.factor.refactor(&a)?;
                    f.dt = dt;
                }
                None => {
                    self.factor = Some(StepFactor {
                        dt,
                        factor: LdltFactor::new(&a, Some(self.pivot_signs()))?,
                    });
                }
            }
        }
        Ok(&self.factor.as_ref().expect("factored above").factor)
    }

    /// The step matrix in the free numbering, [c K + c_M M, −σQ; −σQᵀ,
    /// −σ²(S + ΔtH)] with c = 1: the module docs' for `mass_coefficient` =
    /// 0, the GN22 step's ([`super::dynamic`]) for c_M = 2/(β₂Δt²).
    pub(crate) fn step_matrix(
        &self,
        mass_coefficient: f64,
        dt: f64,
    ) -> Result<SymMatrix, FactorError> {
        let d = &self.parts.dofs;
        let inertia = mass_coefficient != 0.0;
        let mut a = TripletBuilder::with_capacity(
            d.n,
            2 * self.parts.stiffness.nnz() * (1 + usize::from(inertia))
                + 2 * self.parts.coupling.len()
                + 4 * self.parts.flow.nnz(),
        );
        self.step_triplets(&d.u, &d.p, &[], mass_coefficient, dt, &mut |i, j, v| {
            a.add(i, j, v)
        });
        a.try_build()
    }

    /// The triplets (full-matrix convention, [`TripletBuilder::add`]) of
    /// the step matrix of [`Self::step_matrix`] in the free numbering
    /// `u_free`, `p_free` (raw u DOF, corner node → free index), with the
    /// coupling entries `extra_coupling` (raw u, corner, value) after Q's:
    /// the one assembly of the step matrix, also the hydraulic crack's
    /// ([`super::hydraulic`]: its own pressure ties, its face coupling, its
    /// crack terms added after these).
    pub(crate) fn step_triplets(
        &self,
        u_free: &[Option<usize>],
        p_free: &[Option<usize>],
        extra_coupling: &[(usize, usize, f64)],
        mass_coefficient: f64,
        dt: f64,
        add: &mut dyn FnMut(usize, usize, f64),
    ) {
        let sigma = self.parts.material.shear;
        // u × p: the two indices never coincide.
        for &(i, k, v) in self.parts.coupling.iter().chain(extra_coupling) {
            if let (Some(r), Some(c)) = (u_free[i], p_free[k]) {
                add(r, c, -sigma * v);
                if r != c {
                    add(c, r, -sigma * v);
                }
            }
        }
        // Both triangles of a raw off-diagonal entry (i, j), also when two
        // tied raw DOFs share the free index (then twice onto its diagonal).
        let mut both = |i: usize, j: usize, r: usize, c: usize, v: f64| {
            add(r, c, v);
            if i != j {
                add(c, r, v);
            }
        };
        for_each_upper(&self.parts.stiffness, |i, j, v| {
            if let (Some(r), Some(c)) = (u_free[i], u_free[j]) {
                both(i, j, r, c, v);
            }
        });
        if mass_coefficient != 0.0 {
            for_each_upper(&self.parts.mass, |i, j, v| {
                if let (Some(r), Some(c)) = (u_free[i], u_free[j]) {
                    both(i, j, r, c, mass_coefficient * v);
                }
            });
        }
        for (mat, coef) in [(&self.parts.storage, 1.0), (&self.parts.flow, dt)] {
            for_each_upper(mat, |k, l, v| {
                if let (Some(r), Some(c)) = (p_free[k], p_free[l]) {
                    both(k, l, r, c, -sigma * sigma * coef * v);
                }
            });
        }
    }

    /// The pivot signs of the quasi-definite step matrix: + for the
    /// displacements, − for the pressures.
    pub(crate) fn pivot_signs(&self) -> Vec<i8> {
        let d = &self.parts.dofs;
        let mut signs = vec![1i8; d.n];
        signs[d.n_u..].iter_mut().for_each(|x| *x = -1);
        signs
    }

    fn check_state(&self, s: &PoroState) -> Result<(), PoroError> {
        if s.u.len() != self.mesh.nodes.len() || s.p.len() != self.mesh.corner_count {
            return Err(PoroError::StateSize {
                nodes: s.u.len(),
                pressures: s.p.len(),
                mesh_nodes: self.mesh.nodes.len(),
                mesh_corners: self.mesh.corner_count,
            });
        }
        Ok(())
    }

    /// One backward-Euler step of length `dt` from `prev` (module docs).
    pub fn step(&mut self, prev: &PoroState, dt: f64) -> Result<PoroState, PoroError> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(PoroError::TimeStep(dt));
        }
        self.check_state(prev)?;
        let (nu_raw, np_raw) = (self.parts.dofs.u.len(), self.parts.dofs.p.len());
        let (ubar, pbar) = self.prescribed_values(1.0);
        // r_u = f_u − K ū + Q p̄.
        let mut ru: Vec<f64> = self
            .parts
            .f_u
            .iter()
            .map(|f| self.parts.traction_scale * f)
            .collect();
        let mut ku = vec![0.0; nu_raw];
        self.parts.stiffness.mul_vec(&ubar, &mut ku);
        mul_add(&self.parts.coupling, &pbar, &mut ru);
        for (r, k) in ru.iter_mut().zip(&ku) {
            *r -= k;
        }
        // r_p = −Δt f_p − Qᵀ uₙ − S pₙ + Qᵀ ū + (S + Δt H) p̄.
        let un = prev.u_flat();
        let w: Vec<f64> = ubar.iter().zip(&un).map(|(b, n)| b - n).collect();
        let mut rp: Vec<f64> = self.parts.f_p.iter().map(|f| -dt * f).collect();
        mul_t_add(&self.parts.coupling, &w, &mut rp);
        let dp: Vec<f64> = pbar.iter().zip(&prev.p).map(|(b, n)| b - n).collect();
        let mut sp = vec![0.0; np_raw];
        self.parts.storage.mul_vec(&dp, &mut sp);
        let mut hp = vec![0.0; np_raw];
        self.parts.flow.mul_vec(&pbar, &mut hp);
        for k in 0..np_raw {
            rp[k] += sp[k] + dt * hp[k];
        }
        let mut x = self.gather(&ru, &rp);
        self.factor_for(dt)?.solve_in_place(&mut x);
        Ok(self.scatter(&x, &ubar, &pbar)?)
    }

    /// The prescribed values ū (raw u) and p̄ (corner nodes) at `load` times
    /// their unit-load values, zero at free DOFs.
    pub(crate) fn prescribed_values(&self, load: f64) -> (Vec<f64>, Vec<f64>) {
        let d = &self.parts.dofs;
        let ubar = (0..d.u.len())
            .map(|i| {
                if d.u[i].is_none() {
                    load * self.parts.u_presc[i]
                } else {
                    0.0
                }
            })
            .collect();
        let pbar = (0..d.p.len())
            .map(|k| {
                if d.p[k].is_none() {
                    load * self.parts.p_presc[k]
                } else {
                    0.0
                }
            })
            .collect();
        (ubar, pbar)
    }

    /// The right-hand side in the free numbering from the raw rows r_u, r_p:
    /// a rigid plate's rows summed into its one unknown, the pressure rows
    /// scaled by σ.
    pub(crate) fn gather(&self, ru: &[f64], rp: &[f64]) -> Vec<f64> {
        let sigma = self.parts.material.shear;
        let mut x = vec![0.0; self.parts.dofs.n];
        for (i, f) in self.parts.dofs.u.iter().enumerate() {
            if let Some(f) = f {
                x[*f] += ru[i];
            }
        }
        for (k, f) in self.parts.dofs.p.iter().enumerate() {
            if let Some(f) = f {
                x[*f] = sigma * rp[k];
            }
        }
        x
    }

    /// The state from a solution `x` in the free numbering (p unscaled) and
    /// the prescribed values; an error if the solution is not finite.
    pub(crate) fn scatter(
        &self,
        x: &[f64],
        ubar: &[f64],
        pbar: &[f64],
    ) -> Result<PoroState, FactorError> {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FactorError::NonFinite(format!(
                "unknown {i} of the solution"
            )));
        }
        let d = &self.parts.dofs;
        let sigma = self.parts.material.shear;
        let u = (0..d.u.len() / 2)
            .map(|n| [0, 1].map(|c| d.u[2 * n + c].map_or(ubar[2 * n + c], |f| x[f])))
            .collect();
        let p = (0..d.p.len())
            .map(|k| d.p[k].map_or(pbar[k], |f| sigma * x[f]))
            .collect();
        Ok(PoroState { u, p })
    }

    /// Nodal force residuals K u − Q p − f_u (raw): at a prescribed displacement, the reaction it exerts.
    pub fn force_residual(&self, s: &PoroState) -> Vec<f64> {
        let u = s.u_flat();
        let mut r = vec![0.0; u.len()];
        self.parts.stiffness.mul_vec(&u, &mut r);
        let mut qp = vec![0.0; u.len()];
        mul_add(&self.parts.coupling, &s.p, &mut qp);
        for i in 0..u.len() {
            r[i] -= qp[i] + self.parts.traction_scale * self.parts.f_u[i];
        }
        r
    }

    /// Fluid residuals of the step `prev` → `next` over `dt`, per corner node:
    /// Qᵀ(u − uₙ) + S(p − pₙ) + Δt (H p − f_p). Zero (to round-off) at free
    /// pressures; at a prescribed pressure, the volume of fluid the
    /// constraint lets in during the step (Δt × the inflow there; negative
    /// where the drained side takes fluid out).
    pub fn fluid_residual(&self, prev: &PoroState, next: &PoroState, dt: f64) -> Vec<f64> {
        let np = self.mesh.corner_count;
        let du: Vec<f64> = next
            .u_flat()
            .iter()
            .zip(prev.u_flat())
            .map(|(a, b)| a - b)
            .collect();
        let mut r = vec![0.0; np];
        mul_t_add(&self.parts.coupling, &du, &mut r);
        let dp: Vec<f64> = next.p.iter().zip(&prev.p).map(|(a, b)| a - b).collect();
        let mut sp = vec![0.0; np];
        self.parts.storage.mul_vec(&dp, &mut sp);
        let mut hp = vec![0.0; np];
        self.parts.flow.mul_vec(&next.p, &mut hp);
        for k in 0..np {
            r[k] += sp[k] + dt * (hp[k] - self.parts.f_p[k]);
        }
        r
    }

    /// The nodal inflow vector f_p (the side inflows' consistent shares).
    pub fn inflow(&self) -> &[f64] {
        &self.parts.f_p
    }

    /// The free numbering of the boundary conditions (plates tied, prescribed DOFs `None`).
    pub fn dofs(&self) -> &Dofs {
        &self.parts.dofs
    }

    /// The nodal forces f_u of the side tractions (raw).
    pub fn forces(&self) -> &[f64] {
        &self.parts.f_u
    }

    /// The prescribed displacement values (raw; meaningful where [`Self::dofs`] has `None`).
    pub fn prescribed_displacements(&self) -> &[f64] {
        &self.parts.u_presc
    }

    /// The prescribed pressure values (per corner node; meaningful where prescribed).
    pub fn prescribed_pressures(&self) -> &[f64] {
        &self.parts.p_presc
    }

    /// Biot's free energy of a state: ½ uᵀ K u + ½ pᵀ S p (the drained strain
    /// energy plus the fluid's stored energy ½ p²/M, per unit thickness).
    pub fn energy(&self, s: &PoroState) -> f64 {
        let u = s.u_flat();
        let mut ku = vec![0.0; u.len()];
        self.parts.stiffness.mul_vec(&u, &mut ku);
        let mut sp = vec![0.0; s.p.len()];
        self.parts.storage.mul_vec(&s.p, &mut sp);
        0.5 * (dot(&u, &ku) + dot(&s.p, &sp))
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Call `f(i, j, v)` for every stored upper-triangle entry (i ≤ j) of `a`.
pub(crate) fn for_each_upper(a: &SymMatrix, mut f: impl FnMut(usize, usize, f64)) {
    let (cp, ri, v) = (a.col_ptr(), a.row_idx(), a.values());
    for j in 0..a.n() {
        for p in cp[j] as usize..cp[j + 1] as usize {
            f(ri[p] as usize, j, v[p]);
        }
    }
}

/// P2 displacement and P1 pressure of `state` in element `e` at area coordinates `l`.
pub fn evaluate(mesh: &TriMesh, state: &PoroState, e: usize, l: [f64; 3]) -> ([f64; 2], f64) {
    let el = &mesh.elements[e];
    let (n, _) = p2::shape(l);
    let mut u = [0.0; 2];
    for a in 0..6 {
        u[0] += n[a] * state.u[el[a]][0];
        u[1] += n[a] * state.u[el[a]][1];
    }
    let p = (0..3).map(|k| l[k] * state.p[el[k]]).sum();
    (u, p)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, generate};

    pub(crate) fn uniform_sizing(h: f64) -> MeshSizing {
        MeshSizing {
            h_tip: h,
            h_crack: h,
            h_far: h,
            grading: 1.0,
            min_angle_deg: 25.0,
        }
    }

    pub(crate) fn roller(dir: usize) -> SideCondition {
        let mut d = [None, None];
        d[dir] = Some(0.0);
        SideCondition {
            displacement: d,
            ..SideCondition::FREE
        }
    }

    /// Patch checks of the element matrices on one triangle: Q_e summed over
    /// its pressure shapes integrates div N (zero over all nodes), u = (x, 0)
    /// gives α ∫ L_k = α A/3; S sums to A/M; H annihilates constants; the
    /// mass sums to ρA.
    #[test]
    fn element_matrices_pass_patch_checks() {
        let t = Triangle::new([[0.3, -0.2], [1.4, 0.1], [0.5, 0.9]]);
        let alpha = 0.7;
        let q = element_coupling(&t, alpha);
        let nodes: Vec<[f64; 2]> = (0..6)
            .map(|a| {
                if a < 3 {
                    t.corners[a]
                } else {
                    let [i, j] = p2::EDGE_CORNERS[a - 3];
                    let (p, r) = (t.corners[i], t.corners[j]);
                    [0.5 * (p[0] + r[0]), 0.5 * (p[1] + r[1])]
                }
            })
            .collect();
        for d in 0..2 {
            let tot: f64 = (0..6).map(|a| q[2 * a + d].iter().sum::<f64>()).sum();
            assert!(tot.abs() < 1e-14);
        }
        for k in 0..3 {
            let v: f64 = (0..6).map(|a| nodes[a][0] * q[2 * a][k]).sum();
            assert!((v - alpha * t.area / 3.0).abs() < 1e-14, "{v}");
        }
        let s = element_storage(&t, 0.25);
        let tot: f64 = s.iter().flatten().sum();
        assert!((tot - 0.25 * t.area).abs() < 1e-15);
        let h = element_flow(&t, 2.0);
        for row in &h {
            assert!(row.iter().sum::<f64>().abs() < 1e-14);
        }
        let m = element_mass(&t, 3.0);
        let tot: f64 = m.iter().flatten().sum();
        assert!((tot - 3.0 * t.area).abs() < 1e-13);
    }

    /// One parameter set of the Terzaghi column.
    #[derive(Debug, Clone, Copy)]
    struct Terzaghi {
        material: PoroMaterial,
        /// The step load σ₀ on the top (compression positive), Pa.
        load: f64,
    }

    impl Terzaghi {
        /// K_v = λ + 2G.
        fn kv(&self) -> f64 {
            self.material.constrained_modulus()
        }
        /// The undrained pressure p₀ = α M σ₀ / (α² M + K_v) (= B σ₀ in uniaxial strain).
        fn p0(&self) -> f64 {
            let m = &self.material;
            let a = m.biot_coefficient;
            a * self.load / (a * a + self.kv() * m.storage())
        }
        /// The consolidation coefficient c = (k/μ) / (α²/K_v + 1/M).
        fn c(&self) -> f64 {
            let m = &self.material;
            let a = m.biot_coefficient;
            m.mobility / (a * a / self.kv() + m.storage())
        }
    }

    /// Mode amplitudes of the Terzaghi series after the time history `steps`
    /// (each a ΔT_v): exact e^{−M² T_v} when `exact`, else the backward-Euler
    /// factors Π 1/(1 + M² ΔT_v) of the same steps (the time-discrete,
    /// space-exact solution).
    fn amplitudes(steps: &[f64], exact: bool, terms: usize) -> Vec<(f64, f64)> {
        let tv: f64 = steps.iter().sum();
        (0..terms)
            .map(|n| {
                let m = (2 * n + 1) as f64 * std::f64::consts::FRAC_PI_2;
                let a = if exact {
                    (-m * m * tv).exp()
                } else {
                    steps.iter().map(|d| 1.0 / (1.0 + m * m * d)).product()
                };
                (m, a)
            })
            .collect()
    }

    /// p/p₀ at depth ζ = z/H from the drained face: Σ (2/M) sin(Mζ) a_n.
    fn series_p(modes: &[(f64, f64)], zeta: f64) -> f64 {
        modes
            .iter()
            .map(|(m, a)| 2.0 / m * (m * zeta).sin() * a)
            .sum()
    }

    /// H² |∂²(p/p₀)/∂z²| at ζ: Σ 2M sin(Mζ) a_n.
    fn series_p_zz(modes: &[(f64, f64)], zeta: f64) -> f64 {
        modes
            .iter()
            .map(|(m, a)| 2.0 * m * (m * zeta).sin() * a)
            .sum::<f64>()
            .abs()
    }

    /// (1/(p₀H)) ∫ p dz = Σ (2/M²) a_n.
    fn series_mean(modes: &[(f64, f64)]) -> f64 {
        modes.iter().map(|(m, a)| 2.0 / (m * m) * a).sum()
    }

    /// The oedometer column W × H = 0.25 × 1 m, meshed unstructured at size
    /// h: u_x = 0 on the sides, u_y = 0 at the bottom, the step load σ₀ on
    /// the top, drained top (p = 0), impervious elsewhere.
    fn column(h: f64) -> TriMesh {
        let domain = CrackedDomain {
            width: 0.25,
            height: 1.0,
            crack: Vec::new(),
        };
        generate(&domain, &uniform_sizing(h)).unwrap()
    }

    fn column_boundary(load: f64) -> Boundary {
        Boundary {
            bottom: roller(1),
            right: roller(0),
            left: roller(0),
            top: SideCondition {
                traction: [0.0, -load],
                pressure: PressureCondition::Prescribed(0.0),
                ..SideCondition::FREE
            },
        }
    }

    /// Errors of one Terzaghi run at one check time.
    #[derive(Debug, Clone, Copy)]
    struct TerzaghiCheck {
        tv: f64,
        /// max |p − p_T| / p₀ over the corner nodes.
        pressure: f64,
        /// max |p − p_BE| / p₀: the spatial part (p_BE: backward Euler exact in space).
        spatial: f64,
        /// max |p_BE − p_T| / p₀: the time-discretization part, from the closed form.
        temporal: f64,
        /// h_max² max |∂²(p/p₀)/∂z²|: the P1 interpolation scale.
        curvature: f64,
        /// |w − w_T| / (w_∞ − w₀): the settlement error relative to the consolidation settlement.
        settlement: f64,
        /// The same for the backward-Euler settlement.
        settlement_temporal: f64,
        /// |w − w_BE| / (w_∞ − w₀): its spatial part.
        settlement_spatial: f64,
    }

    /// Run the column at size h with ΔT_v after a first undrained step of
    /// ΔT_v = 10⁻⁸, checking at `checks` (T_v values, multiples of ΔT_v).
    fn terzaghi_run(set: &Terzaghi, h: f64, dtv: f64, checks: &[f64]) -> Vec<TerzaghiCheck> {
        let mesh = column(h);
        let h_max = (0..mesh.elements.len())
            .map(|e| mesh.element_size(e))
            .fold(0.0, f64::max);
        let mut sys = PoroSystem::new(&mesh, set.material, &column_boundary(set.load)).unwrap();
        let t_ref = 1.0 / set.c();
        let (p0, kv, a) = (set.p0(), set.kv(), set.material.biot_coefficient);
        let top = mesh
            .nodes
            .iter()
            .position(|x| (x[1] - 1.0).abs() < 1e-12)
            .expect("a node on the top");
        let mut state = PoroState::zeros(&mesh);
        let mut steps = vec![1e-8];
        state = sys.step(&state, steps[0] * t_ref).unwrap();
        let mut out = Vec::new();
        for &tv_check in checks {
            let n = ((tv_check - steps.iter().skip(1).sum::<f64>()) / dtv).round() as usize;
            for _ in 0..n {
                state = sys.step(&state, dtv * t_ref).unwrap();
                steps.push(dtv);
            }
            let tv: f64 = steps.iter().sum();
            let exact = amplitudes(&steps, true, 400);
            let be = amplitudes(&steps, false, 4000);
            let mut c = TerzaghiCheck {
                tv,
                pressure: 0.0,
                spatial: 0.0,
                temporal: 0.0,
                curvature: 0.0,
                settlement: 0.0,
                settlement_temporal: 0.0,
                settlement_spatial: 0.0,
            };
            for k in 0..mesh.corner_count {
                let zeta = 1.0 - mesh.nodes[k][1];
                let (pt, pb) = (series_p(&exact, zeta), series_p(&be, zeta));
                let ph = state.p[k] / p0;
                c.pressure = c.pressure.max((ph - pt).abs());
                c.spatial = c.spatial.max((ph - pb).abs());
                c.temporal = c.temporal.max((pb - pt).abs());
            }
            for i in 0..=200 {
                let zeta = f64::from(i) / 200.0;
                c.curvature = c.curvature.max(h_max * h_max * series_p_zz(&exact, zeta));
            }
            // Settlement w = (σ₀ H − α ∫ p dz)/K_v; consolidation part (w_∞ − w₀) = α p₀ H / K_v.
            let settle = |modes: &[(f64, f64)]| (set.load - a * p0 * series_mean(modes)) / kv;
            let scale = a * p0 / kv;
            let wh = -state.u[top][1];
            c.settlement = (wh - settle(&exact)).abs() / scale;
            c.settlement_temporal = (settle(&be) - settle(&exact)).abs() / scale;
            c.settlement_spatial = (wh - settle(&be)).abs() / scale;
            out.push(c);
        }
        out
    }

    /// The three parameter sets: the cohesive FEM's (incompressible
    /// constituents), a stiff rock with compressible constituents, a soft
    /// soil with α = 0.6 and a small M.
    fn terzaghi_sets() -> [Terzaghi; 3] {
        [
            Terzaghi {
                material: PoroMaterial {
                    shear: 1e7,
                    nu: 0.25,
                    biot_coefficient: 1.0,
                    biot_modulus: f64::INFINITY,
                    mobility: 1e-9,
                    density: 2000.0,
                },
                load: 1e5,
            },
            Terzaghi {
                material: PoroMaterial {
                    shear: 5e9,
                    nu: 0.2,
                    biot_coefficient: 0.8,
                    biot_modulus: 2e10,
                    mobility: 1e-15,
                    density: 2400.0,
                },
                load: 2e6,
            },
            Terzaghi {
                material: PoroMaterial {
                    shear: 3e6,
                    nu: 0.35,
                    biot_coefficient: 0.6,
                    biot_modulus: 5e6,
                    mobility: 5e-8,
                    density: 1800.0,
                },
                load: 3e4,
            },
        ]
    }

    /// The Terzaghi check times: early (the drained face's layer √(c t) =
    /// 0.1 H) to late (the first mode only).
    const TERZAGHI_TIMES: [f64; 4] = [0.01, 0.05, 0.2, 0.6];

    /// Terzaghi consolidation (PHYSICS.md §6, generalised to α and M:
    /// p₀ = α M σ₀/(α² M + K_v), c = (k/μ)/(α²/K_v + 1/M)) on an unstructured
    /// mesh of the column, for the three parameter sets, at h = 0.05 H and
    /// ΔT_v = 2·10⁻³ after an undrained first step. The error splits into
    /// * the time part p_BE − p_T, known in closed form (the series with
    ///   the backward-Euler factors Π 1/(1 + M_n² ΔT_v) in place of e^{−M_n² T_v}),
    /// * the space part p_h − p_BE, bounded by the P1 interpolation error of
    ///   the pressure: ½ R² max |∂²p/∂z²| ≤ (h_max²/6) max |∂²p/∂z²| (R the
    ///   circumradius, ≤ h_max/√3 for the acute triangles of the mesh;
    ///   ∂²p/∂z² from the closed form).
    ///
    /// Asserted at every check time: the space part of the pressure and of
    /// the settlement below (h_max²/6) max|∂²p/∂z²| (relative to p₀ and to
    /// the consolidation settlement α p₀ H/K_v), and so the total pressure
    /// error below the time part plus that bound. Measured (all three sets
    /// alike: the dimensionless problem is the same, which checks p₀ and c):
    /// the space part is 0.05 × h_max² max|p''| (a third of the bound), the
    /// total 2.5·10⁻² at T_v = 0.01 and 1.0·10⁻³ at 0.6, dominated by the
    /// time part (docs/validation-crack-path.md).
    #[test]
    fn terzaghi_consolidation_three_parameter_sets() {
        for (i, set) in terzaghi_sets().iter().enumerate() {
            for c in terzaghi_run(set, 0.05, 2e-3, &TERZAGHI_TIMES) {
                let bound = c.curvature / 6.0;
                eprintln!("set {i}: {c:?}");
                assert!(c.spatial < bound, "set {i} T_v {}: {c:?}", c.tv);
                assert!(c.settlement_spatial < bound, "set {i} T_v {}: {c:?}", c.tv);
                assert!(c.pressure < c.temporal + bound, "set {i}: {c:?}");
                assert!(
                    c.settlement < c.settlement_temporal + bound,
                    "set {i}: {c:?}"
                );
            }
        }
    }

    /// Refinement: h and ΔT_v halved (0.05 H, 2·10⁻³ → 0.025 H, 10⁻³). The
    /// total error, dominated by backward Euler (first order), falls by 2
    /// (asserted: 1.6 to 2.6); its space part (P1 pressure, second order)
    /// by 4 (asserted: ≥ 3). Measured: total 1.8–2.2, space 3.8–5.4.
    #[test]
    fn terzaghi_refinement_halves_the_error() {
        let set = terzaghi_sets()[1];
        let coarse = terzaghi_run(&set, 0.05, 2e-3, &TERZAGHI_TIMES);
        let fine = terzaghi_run(&set, 0.025, 1e-3, &TERZAGHI_TIMES);
        for (c, f) in coarse.iter().zip(&fine) {
            let (total, space) = (c.pressure / f.pressure, c.spatial / f.spatial);
            eprintln!(
                "T_v {}: total ratio {total:.2}, space ratio {space:.2}",
                c.tv
            );
            assert!((1.6..2.6).contains(&total), "T_v {}: {total}", c.tv);
            assert!(space > 3.0, "T_v {}: {space}", c.tv);
        }
    }

    /// The table of docs/validation-crack-path.md: `cargo test --release
    /// --lib terzaghi_table -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn terzaghi_table() {
        for (i, set) in terzaghi_sets().iter().enumerate() {
            for (h, dtv) in [(0.05, 2e-3), (0.025, 1e-3), (0.0125, 5e-4)] {
                for c in terzaghi_run(set, h, dtv, &TERZAGHI_TIMES) {
                    eprintln!(
                        "| {} | {h} | {dtv:e} | {:.2} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
                        i + 1,
                        c.tv,
                        c.pressure,
                        c.temporal,
                        c.spatial,
                        c.curvature / 6.0,
                        c.settlement,
                        c.settlement_spatial
                    );
                }
            }
        }
    }

    /// Undrained patch tests (Skempton): all sides impervious, so a uniform
    /// pressure is exact for any Δt (H annihilates it) and the response is
    /// the undrained one, reproduced to round-off on an unstructured mesh.
    /// * uniaxial strain (u_x = 0 on the sides, u_y = 0 at the bottom, σ₀ on
    ///   the top): p = α M σ₀/(α² M + K_v), K_v = λ + 2G;
    /// * in-plane isotropic compression (rollers on the bottom and the left,
    ///   σ₀ on the top and the right; plane strain, ε_zz = 0): with ε_xx =
    ///   ε_yy = ε and no fluid content change (2αε + p/M = 0),
    ///   p = α M σ₀/(α² M + λ + G), the plane-strain Skempton coefficient
    ///   B = α M/(α² M + K_2D) of the in-plane bulk modulus K_2D = λ + G.
    #[test]
    fn undrained_response_is_skempton() {
        let material = PoroMaterial {
            shear: 5e9,
            nu: 0.2,
            biot_coefficient: 0.8,
            biot_modulus: 2e10,
            mobility: 1e-15,
            density: 2400.0,
        };
        let load = 2e6;
        let domain = CrackedDomain {
            width: 1.3,
            height: 0.9,
            crack: Vec::new(),
        };
        let mesh = generate(&domain, &uniform_sizing(0.15)).unwrap();
        let (lambda, g) = crate::solvers::cohesive::continuum::lame(material.shear, material.nu);
        let (a, m) = (material.biot_coefficient, material.biot_modulus);
        let loaded = |t: [f64; 2]| SideCondition {
            traction: t,
            ..SideCondition::FREE
        };
        let cases = [
            (
                Boundary {
                    bottom: roller(1),
                    right: roller(0),
                    left: roller(0),
                    top: loaded([0.0, -load]),
                },
                a * m * load / (a * a * m + lambda + 2.0 * g),
            ),
            (
                Boundary {
                    bottom: roller(1),
                    left: roller(0),
                    right: loaded([-load, 0.0]),
                    top: loaded([0.0, -load]),
                },
                a * m * load / (a * a * m + lambda + g),
            ),
        ];
        for (boundary, want) in cases {
            let mut sys = PoroSystem::new(&mesh, material, &boundary).unwrap();
            for dt in [0.0, 1e3] {
                let s = sys.step(&PoroState::zeros(&mesh), dt).unwrap();
                for (k, p) in s.p.iter().enumerate() {
                    assert!(
                        (p - want).abs() < 1e-11 * want,
                        "node {k}: p = {p}, want {want}"
                    );
                }
            }
        }
    }

    /// α ∮ Δu·n ds over the outer boundary and both crack faces (Simpson's
    /// rule, exact for the quadratic traces), n out of the solid.
    fn boundary_volume_change(mesh: &TriMesh, du: &[[f64; 2]], alpha: f64) -> f64 {
        let edge = |nodes: [usize; 3], outward_sign: f64| {
            let (a, b) = (mesh.nodes[nodes[0]], mesh.nodes[nodes[2]]);
            // Right normal of a → b times its length.
            let n = [outward_sign * (b[1] - a[1]), -outward_sign * (b[0] - a[0])];
            let mean = |d: usize| {
                du[nodes[0]][d] / 6.0 + 2.0 * du[nodes[1]][d] / 3.0 + du[nodes[2]][d] / 6.0
            };
            mean(0) * n[0] + mean(1) * n[1]
        };
        // Boundary edges run counter-clockwise (domain on the left): n is the right normal.
        let outer: f64 = mesh.boundary_edges.iter().map(|b| edge(b.nodes, 1.0)).sum();
        // The plus face's solid lies left of the polyline, so its outward normal is the right normal.
        let faces: f64 = mesh
            .crack_edges
            .iter()
            .map(|e| edge(e.plus, 1.0) + edge(e.minus, -1.0))
            .sum();
        alpha * (outer + faces)
    }

    /// Mass conservation per step on a cracked domain with every kind of
    /// side condition (drained at 0 on the top, drained at p₁ ≠ 0 on the
    /// right, an inflow on the left, impervious bottom and crack faces):
    /// the fluid the sides let in, Δt Σ f_p, plus what the drained sides
    /// let in (their fluid residuals), equals the volume change
    /// α ∮ Δu·n ds (boundary and crack faces, computed from the boundary
    /// displacements) plus the storage change ∫ Δp/M dA (computed by
    /// quadrature from the nodal pressures), to 10⁻¹⁰ of the largest term,
    /// at every step; the free nodes' residuals vanish to the same bound.
    #[test]
    fn fluid_mass_is_conserved_every_step() {
        let material = PoroMaterial {
            shear: 3e6,
            nu: 0.35,
            biot_coefficient: 0.6,
            biot_modulus: 5e6,
            mobility: 5e-8,
            density: 1800.0,
        };
        let domain = CrackedDomain {
            width: 2.0,
            height: 1.5,
            crack: vec![[0.6, 0.6], [1.0, 0.75], [1.4, 0.8]],
        };
        let sizing = MeshSizing {
            h_tip: 0.03,
            h_crack: 0.06,
            h_far: 0.3,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let mesh = generate(&domain, &sizing).unwrap();
        let boundary = Boundary {
            bottom: roller(1),
            left: SideCondition {
                pressure: PressureCondition::Inflow(2e-6),
                ..roller(0)
            },
            right: SideCondition {
                traction: [-1e4, 2e3],
                pressure: PressureCondition::Prescribed(5e3),
                ..SideCondition::FREE
            },
            top: SideCondition {
                traction: [1e3, -3e4],
                pressure: PressureCondition::Prescribed(0.0),
                ..SideCondition::FREE
            },
        };
        let mut sys = PoroSystem::new(&mesh, material, &boundary).unwrap();
        let inflow: f64 = sys.inflow().iter().sum();
        let mut prev = PoroState::zeros(&mesh);
        for (i, dt) in [1e-3, 0.01, 0.01, 0.1, 1.0, 1.0, 10.0]
            .into_iter()
            .enumerate()
        {
            let next = sys.step(&prev, dt).unwrap();
            let r = sys.fluid_residual(&prev, &next, dt);
            let drained: f64 = (0..mesh.corner_count)
                .filter(|&k| sys.pressure_prescribed(k))
                .map(|k| r[k])
                .sum();
            let du: Vec<[f64; 2]> = next
                .u
                .iter()
                .zip(&prev.u)
                .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
                .collect();
            let volume = boundary_volume_change(&mesh, &du, material.biot_coefficient);
            let storage: f64 = mesh
                .elements
                .iter()
                .enumerate()
                .map(|(e, el)| {
                    let dp: f64 = (0..3).map(|k| next.p[el[k]] - prev.p[el[k]]).sum();
                    mesh.triangle(e).area / 3.0 * dp * material.storage()
                })
                .sum();
            let terms = [dt * inflow, drained, volume, storage];
            let scale = terms.iter().fold(0.0f64, |m, t| m.max(t.abs()));
            let imbalance = (dt * inflow + drained - volume - storage).abs() / scale;
            let free = (0..mesh.corner_count)
                .filter(|&k| !sys.pressure_prescribed(k))
                .fold(0.0f64, |m, k| m.max(r[k].abs()))
                / scale;
            eprintln!(
                "step {i} dt {dt}: in {:.3e} drained {drained:.3e} volume {volume:.3e} storage {storage:.3e}: imbalance {imbalance:.1e}, free residual {free:.1e}",
                dt * inflow
            );
            assert!(imbalance < 1e-10 && free < 1e-10, "step {i}");
            prev = next;
        }
    }

    /// The oscillation measures of [`first_step_oscillation`] from the
    /// pressure nodes' (height y, p/p₀).
    fn oscillation(nodes: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
        let mut out = (0.0f64, f64::NEG_INFINITY, f64::INFINITY, 0.0);
        for (y, r) in nodes {
            if y < 0.5 {
                out.0 = out.0.max((r - 1.0).abs());
            }
            if y < 1.0 - 1e-12 {
                if r - 1.0 > out.1 {
                    out.1 = r - 1.0;
                    out.3 = 1.0 - y;
                }
                out.2 = out.2.min(r);
            }
        }
        out
    }

    /// The undrained first step's pressure oscillation (the inf–sup check)
    /// on a column of height 1 at element size `h`, incompressible
    /// constituents, ΔT_v = 10⁻⁸: (max |p/p₀ − 1| below mid-depth,
    /// max p/p₀ − 1, min p/p₀, the depth of that maximum) over the corner
    /// nodes off the drained face.
    fn first_step_oscillation(h: f64) -> (f64, f64, f64, f64) {
        let set = terzaghi_sets()[0];
        let mesh = column(h);
        let mut sys = PoroSystem::new(&mesh, set.material, &column_boundary(set.load)).unwrap();
        let s = sys.step(&PoroState::zeros(&mesh), 1e-8 / set.c()).unwrap();
        oscillation((0..mesh.corner_count).map(|k| (mesh.nodes[k][1], s.p[k] / set.p0())))
    }

    /// The same for the cohesive FEM's Q9/Q4 column (1 × 20 elements of
    /// 0.1 × 0.05, its Terzaghi test's set-up).
    fn first_step_oscillation_q9q4() -> (f64, f64, f64, f64) {
        use crate::solvers::cohesive::mesh::{Grading, Mesh};
        use crate::solvers::cohesive::system::{Biot, Material, StepInput, StepSolver};
        let set = terzaghi_sets()[0];
        let m = set.material;
        let mesh = Mesh::new(&Grading::uniform(0.1, 1), &Grading::uniform(1.0, 20));
        let sys = Biot::new(
            mesh.clone(),
            Material {
                shear: m.shear,
                nu: m.nu,
                mobility: m.mobility,
                density: m.density,
            },
            false,
        );
        let mut u_fixed = vec![false; mesh.u_dofs()];
        for node in 0..mesh.nodes() {
            u_fixed[2 * node] = true;
            u_fixed[2 * node + 1] |= node / mesh.gx == 0;
        }
        let mut p_fixed = vec![false; mesh.p_nodes()];
        for i in 0..=mesh.nex {
            p_fixed[mesh.ney * (mesh.nex + 1) + i] = true;
        }
        let mut f_u = vec![0.0; mesh.u_dofs()];
        for (a, w) in crate::solvers::cohesive::interface::lumped_weights(0.1)
            .iter()
            .enumerate()
        {
            f_u[2 * mesh.node(a, mesh.gy - 1) + 1] -= set.load * w;
        }
        let zu = vec![0.0; mesh.u_dofs()];
        let zp = vec![0.0; mesh.p_nodes()];
        let empty = Entries::new();
        let dt = 1e-8 / set.c();
        let mut solver = StepSolver::new(&sys, Dofs::new(&u_fixed, &p_fixed), 0.0, dt);
        let inp = StepInput {
            f_u: &f_u,
            f_p: &zp,
            z: &zu,
            w: &zu,
            u_presc: &zu,
            p_presc: &zp,
            springs: &[],
            crack_flow: &empty,
        };
        let (_, p) = solver.solve(&sys, &inp).unwrap();
        oscillation((0..mesh.p_nodes()).map(|k| {
            let y = mesh.node_xy(mesh.p_node_to_node(k))[1];
            (y, p[k] / set.p0())
        }))
    }

    /// No pressure checkerboard at the first, undrained step (the inf–sup
    /// check; incompressible constituents, ΔT_v = 10⁻⁸, where the closed
    /// form is p = p₀ but within 4·10⁻⁴ H of the drained face): below
    /// mid-depth P2/P1 gives p = p₀ to 10⁻⁵ at h = 0.1, 0.05, 0.025 H
    /// (measured ≤ 4.2·10⁻⁶; Q9/Q4 on its 1 × 20 column: 5.1·10⁻⁷). Within
    /// two elements of the drained face both pairs overshoot
    /// (max p/p₀ − 1: P2/P1 0.54 at every h, Q9/Q4 0.27): the unresolved
    /// layer of a step far below h²/c, the small-time-step oscillation of
    /// consolidation that inf–sup stability does not remove (it fades once
    /// √(cΔt) reaches the element size, as in the Terzaghi runs above);
    /// bounded here by 0.6 (P2/P1) and 0.3 (Q9/Q4), the pressure stays ≥ 0.8 p₀.
    #[test]
    fn first_step_has_no_pressure_checkerboard() {
        let q = first_step_oscillation_q9q4();
        eprintln!("Q9/Q4: {q:?}");
        assert!(
            q.0 < 1e-5 && q.1 < 0.3 && q.2 > 0.8 && q.3 <= 0.1 + 1e-9,
            "{q:?}"
        );
        for h in [0.1, 0.05, 0.025] {
            let o = first_step_oscillation(h);
            eprintln!("P2/P1 h {h}: {o:?}");
            assert!(
                o.0 < 1e-5 && o.1 < 0.6 && o.2 > 0.8 && o.3 < 2.0 * h,
                "h {h}: {o:?}"
            );
        }
    }

    /// The roots α_n of tan α = k α (k = (1 − ν)/(ν_u − ν) > 1), one in
    /// (0, π/2) and one in (nπ, nπ + π/2) for each n ≥ 1, by bisection.
    fn mandel_roots(k: f64, count: usize) -> Vec<f64> {
        use std::f64::consts::{FRAC_PI_2, PI};
        (0..count)
            .map(|n| {
                let base = n as f64 * PI;
                let (mut lo, mut hi) = (base + 1e-12, base + FRAC_PI_2 - 1e-12);
                let f = |a: f64| a.tan() - k * a;
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if f(lo) * f(mid) <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                0.5 * (lo + hi)
            })
            .collect()
    }

    /// Mandel's problem (Cheng & Detournay 1988; Abousleiman et al. 1996):
    /// a plane-strain specimen 2a × 2b squeezed by two rigid frictionless
    /// plates with force 2F, drained on its free sides x = ±a. Quarter
    /// model a = b = 1: u_x = 0 on x = 0, u_y = 0 on y = 0 (both
    /// impervious), the top a rigid plate carrying F (tied u_y), the right
    /// side free and drained. With K = λ + 2G/3, K_u = K + α²M, B = αM/K_u,
    /// ν_u = (3K_u − 2G)/(2(3K_u + G)):
    ///
    /// ```text
    /// p/p̄₀ = 2 Σ_n sin α_n / (α_n − sin α_n cos α_n) (cos(α_n x/a) − cos α_n) a_n,
    /// p̄₀ = F B (1 + ν_u)/(3a), tan α_n = (1 − ν)/(ν_u − ν) α_n,
    /// c = 2 (k/μ) B² G (1 − ν)(1 + ν_u)² / (9 (1 − ν_u)(ν_u − ν)),
    /// ```
    ///
    /// a_n = e^{−α_n² T}, T = c t/a² (or the backward-Euler factors of the
    /// steps, as for Terzaghi). Mandel's effect: p at the centre first rises
    /// above p̄₀. Returns, per check time, (T, max |p − p_M|/p̄₀, max |p − p_BE|/p̄₀,
    /// max |p_BE − p_M|/p̄₀, h_max²/6 max |∂²p/∂x²|/p̄₀, p(0)/p̄₀ exact, p(0)/p̄₀ computed).
    fn mandel_run(h: f64, dtv: f64, checks: &[f64]) -> Vec<[f64; 7]> {
        let material = terzaghi_sets()[1].material;
        let (lambda, g) = crate::solvers::cohesive::continuum::lame(material.shear, material.nu);
        let (alpha, m, nu) = (
            material.biot_coefficient,
            material.biot_modulus,
            material.nu,
        );
        let k_d = lambda + 2.0 * g / 3.0;
        let k_u = k_d + alpha * alpha * m;
        let b = alpha * m / k_u;
        let nu_u = (3.0 * k_u - 2.0 * g) / (2.0 * (3.0 * k_u + g));
        let c = 2.0 * material.mobility * b * b * g * (1.0 - nu) * (1.0 + nu_u).powi(2)
            / (9.0 * (1.0 - nu_u) * (nu_u - nu));
        // The same c as Terzaghi's (k/μ)/(α²/K_v + 1/M): a check of the conversions.
        let c_v = material.mobility / (alpha * alpha / material.constrained_modulus() + 1.0 / m);
        assert!((c - c_v).abs() < 1e-12 * c, "c {c} vs {c_v}");
        let force = 1e6;
        let p_bar = force * b * (1.0 + nu_u) / 3.0;
        let roots = mandel_roots((1.0 - nu) / (nu_u - nu), 2000);
        let coef: Vec<f64> = roots
            .iter()
            .map(|&a| 2.0 * a.sin() / (a - a.sin() * a.cos()))
            .collect();
        let series = |amp: &[f64], x: f64| -> f64 {
            roots
                .iter()
                .zip(&coef)
                .zip(amp)
                .map(|((&a, &k), &w)| k * ((a * x).cos() - a.cos()) * w)
                .sum()
        };
        let series_xx = |amp: &[f64], x: f64| -> f64 {
            roots
                .iter()
                .zip(&coef)
                .zip(amp)
                .map(|((&a, &k), &w)| k * a * a * (a * x).cos() * w)
                .sum::<f64>()
                .abs()
        };
        let domain = CrackedDomain {
            width: 1.0,
            height: 1.0,
            crack: Vec::new(),
        };
        let mesh = generate(&domain, &uniform_sizing(h)).unwrap();
        let h_max = (0..mesh.elements.len())
            .map(|e| mesh.element_size(e))
            .fold(0.0, f64::max);
        let boundary = Boundary {
            bottom: roller(1),
            left: roller(0),
            right: SideCondition {
                pressure: PressureCondition::Prescribed(0.0),
                ..SideCondition::FREE
            },
            top: SideCondition {
                traction: [0.0, -force],
                rigid: [false, true],
                ..SideCondition::FREE
            },
        };
        let mut sys = PoroSystem::new(&mesh, material, &boundary).unwrap();
        let t_ref = 1.0 / c;
        let mut steps = vec![1e-8];
        let mut state = sys
            .step(&PoroState::zeros(&mesh), steps[0] * t_ref)
            .unwrap();
        let centre = (0..mesh.corner_count)
            .find(|&k| mesh.nodes[k][0] == 0.0 && mesh.nodes[k][1] == 0.0)
            .expect("the corner (0, 0)");
        let mut out = Vec::new();
        for &t_check in checks {
            let n = ((t_check - steps.iter().skip(1).sum::<f64>()) / dtv).round() as usize;
            for _ in 0..n {
                state = sys.step(&state, dtv * t_ref).unwrap();
                steps.push(dtv);
            }
            let tv: f64 = steps.iter().sum();
            let exact: Vec<f64> = roots.iter().map(|a| (-a * a * tv).exp()).collect();
            let be: Vec<f64> = roots
                .iter()
                .map(|a| steps.iter().map(|d| 1.0 / (1.0 + a * a * d)).product())
                .collect();
            let mut r = [tv, 0.0, 0.0, 0.0, 0.0, series(&exact, 0.0), 0.0];
            for k in 0..mesh.corner_count {
                let x = mesh.nodes[k][0];
                let (pm, pb, ph) = (series(&exact, x), series(&be, x), state.p[k] / p_bar);
                r[1] = r[1].max((ph - pm).abs());
                r[2] = r[2].max((ph - pb).abs());
                r[3] = r[3].max((pb - pm).abs());
            }
            for i in 0..=200 {
                r[4] = r[4].max(h_max * h_max / 6.0 * series_xx(&exact, f64::from(i) / 200.0));
            }
            r[6] = state.p[centre] / p_bar;
            out.push(r);
        }
        out
    }

    /// Mandel's effect: the centre pressure rises above p̄₀ (the closed form
    /// peaks near T = 0.05 for this material) and the computed pressure
    /// follows the series. Tolerance as for Terzaghi: the space part below
    /// the P1 interpolation bound, the total below the closed-form
    /// backward-Euler error plus that bound; the centre's rise above p̄₀
    /// reproduced within the same total.
    #[test]
    fn mandel_effect() {
        for r in mandel_run(0.05, 1e-3, &[0.01, 0.05, 0.1, 0.3]) {
            eprintln!("Mandel {r:?}");
            let [tv, total, space, time, bound, exact0, computed0] = r;
            assert!(space < bound, "T {tv}: space {space} vs {bound}");
            assert!(total < time + bound, "T {tv}: {total} vs {time} + {bound}");
            assert!(
                (computed0 - exact0).abs() < time + bound,
                "T {tv}: centre {computed0} vs {exact0}"
            );
            if tv < 0.15 {
                assert!(
                    exact0 > 1.0 && computed0 > 1.0,
                    "T {tv}: no Mandel effect: {computed0}"
                );
            }
        }
    }
}
