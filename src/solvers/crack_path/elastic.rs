//! Plane-strain linear elasticity on a P2 triangle mesh of a cracked
//! rectangle (the drained skeleton of PHYSICS.md §4: ∇·σ = 0, σ = D ε),
//! loaded by tractions only.
//!
//! * K = Σ_e ∫ Bᵀ D B dA with the 3-point rule (B is linear on a
//!   straight-sided P2 triangle, so BᵀDB has degree 2: exact);
//! * loads: the far-field stress σ∞ as the traction t = σ∞ n on the four
//!   sides, and a crack-face pressure p as t = −p n on both faces (n the
//!   face's outward normal); a constant traction on a P2 edge of length L
//!   gives the consistent nodal forces t L (1/6, 2/3, 1/6);
//! * the three rigid motions are removed by fixing u at the corner (0, 0) and
//!   u_y at the corner (W, 0): the loads are self-equilibrated, so these
//!   supports carry no reaction and the solution is the traction problem's;
//! * K (SPD) is factored by the crate's sparse LDLᵀ with all pivots checked
//!   positive ([`LdltFactor`]).
//!
//! Stresses: [`Elastic::stress_at`] evaluates D ε in one element;
//! [`Elastic::recovered_stress`] averages the element stresses at each node
//! and interpolates them with the P2 functions (a continuous field, the one
//! the tip rule samples).
//!
//! Local DOF order of an element: 2a + d for node a, d = x, y.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use crate::numerics::sparse::{FactorError, LdltFactor, TripletBuilder};
use crate::numerics::tri::mesh::{Side, TriMesh};
use crate::numerics::tri::p2::{self, Triangle};
use crate::solvers::cohesive::continuum::elasticity;

/// The skeleton's drained elastic constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Shear modulus G.
    pub shear: f64,
    /// Poisson's ratio ν.
    pub nu: f64,
}

impl Material {
    /// Plane-strain modulus E′ = E/(1 − ν²) = 2G/(1 − ν).
    pub fn plane_strain_modulus(&self) -> f64 {
        2.0 * self.shear / (1.0 - self.nu)
    }
}

/// The traction loads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loading {
    /// Far-field stress (σ_xx, σ_yy, σ_xy) applied as tractions on the four sides.
    pub far_field: [f64; 3],
    /// Pressure on both crack faces.
    pub crack_pressure: f64,
}

/// Why an elastic solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElasticError {
    /// The stiffness could not be assembled or factored.
    #[error("elastic stiffness: {0}")]
    Factor(#[from] FactorError),
    /// A displacement that is not finite.
    #[error("the displacement of node {node} is not finite")]
    NonFinite {
        /// The node.
        node: usize,
    },
}

/// An elastic equilibrium on a mesh.
#[derive(Debug, Clone)]
pub struct Elastic<'m> {
    mesh: &'m TriMesh,
    d: [[f64; 3]; 3],
    /// Nodal displacements.
    pub u: Vec<[f64; 2]>,
    /// ½ fᵀu, the stored elastic energy (per unit thickness).
    pub energy: f64,
}

/// Element stiffness (12×12) of the P2 triangle `t` for the elasticity matrix `d`.
pub fn element_stiffness(t: &Triangle, d: &[[f64; 3]; 3]) -> [[f64; 12]; 12] {
    let mut k = [[0.0; 12]; 12];
    for (l, w) in p2::rule_degree2() {
        let (_, g) = t.p2(l);
        // B columns: node a, dir x → [gx, 0, gy]; dir y → [0, gy, gx].
        let mut b = [[0.0; 12]; 3];
        for a in 0..6 {
            b[0][2 * a] = g[a][0];
            b[2][2 * a] = g[a][1];
            b[1][2 * a + 1] = g[a][1];
            b[2][2 * a + 1] = g[a][0];
        }
        let mut db = [[0.0; 12]; 3];
        for r in 0..3 {
            for c in 0..12 {
                db[r][c] = (0..3).map(|s| d[r][s] * b[s][c]).sum();
            }
        }
        let wt = w * t.area;
        for i in 0..12 {
            for j in 0..12 {
                k[i][j] += wt * (0..3).map(|r| b[r][i] * db[r][j]).sum::<f64>();
            }
        }
    }
    k
}

/// Add the consistent forces of the constant traction `t` on the P2 edge (a, mid, b).
pub fn add_edge_traction(f: &mut [f64], mesh: &TriMesh, nodes: [usize; 3], t: [f64; 2]) {
    let (p, q) = (mesh.nodes[nodes[0]], mesh.nodes[nodes[2]]);
    let len = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
    for (n, share) in nodes.iter().zip([1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0]) {
        f[2 * n] += t[0] * len * share;
        f[2 * n + 1] += t[1] * len * share;
    }
}

/// The nodal load vector of `loading` (2 per node).
pub fn load_vector(mesh: &TriMesh, loading: &Loading) -> Vec<f64> {
    let mut f = vec![0.0; 2 * mesh.nodes.len()];
    let [sxx, syy, sxy] = loading.far_field;
    for b in &mesh.boundary_edges {
        let n = match b.side {
            Side::Bottom => [0.0, -1.0],
            Side::Right => [1.0, 0.0],
            Side::Top => [0.0, 1.0],
            Side::Left => [-1.0, 0.0],
        };
        let t = [sxx * n[0] + sxy * n[1], sxy * n[0] + syy * n[1]];
        add_edge_traction(&mut f, mesh, b.nodes, t);
    }
    let p = loading.crack_pressure;
    if p != 0.0 {
        for e in &mesh.crack_edges {
            let (a, b) = (mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            // Left normal of the polyline: the plus face's outward normal is its opposite.
            let left = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
            add_edge_traction(&mut f, mesh, e.plus, [p * left[0], p * left[1]]);
            add_edge_traction(&mut f, mesh, e.minus, [-p * left[0], -p * left[1]]);
        }
    }
    f
}

/// The node nearest to `x`.
fn nearest_node(mesh: &TriMesh, x: [f64; 2]) -> usize {
    (0..mesh.corner_count)
        .min_by(|&a, &b| {
            let da = (mesh.nodes[a][0] - x[0]).powi(2) + (mesh.nodes[a][1] - x[1]).powi(2);
            let db = (mesh.nodes[b][0] - x[0]).powi(2) + (mesh.nodes[b][1] - x[1]).powi(2);
            da.total_cmp(&db)
        })
        .expect("a mesh has nodes")
}

impl<'m> Elastic<'m> {
    /// Solve the traction problem of `loading` on `mesh`.
    pub fn solve(
        mesh: &'m TriMesh,
        material: Material,
        loading: &Loading,
    ) -> Result<Self, ElasticError> {
        let d = elasticity(material.shear, material.nu);
        let ndof = 2 * mesh.nodes.len();
        // Supports: u at the corner (0, 0), u_y at the corner (W, 0).
        let width = mesh.nodes.iter().map(|p| p[0]).fold(0.0, f64::max);
        let (origin, right) = (
            nearest_node(mesh, [0.0, 0.0]),
            nearest_node(mesh, [width, 0.0]),
        );
        let fixed = [2 * origin, 2 * origin + 1, 2 * right + 1];
        let mut eq = vec![usize::MAX; ndof];
        let mut neq = 0;
        for (dof, e) in eq.iter_mut().enumerate() {
            if !fixed.contains(&dof) {
                *e = neq;
                neq += 1;
            }
        }
        let mut k = TripletBuilder::with_capacity(neq, 144 * mesh.elements.len());
        for (e, el) in mesh.elements.iter().enumerate() {
            let ke = element_stiffness(&mesh.triangle(e), &d);
            let dofs: Vec<usize> = (0..12).map(|i| eq[2 * el[i / 2] + i % 2]).collect();
            for i in 0..12 {
                if dofs[i] == usize::MAX {
                    continue;
                }
                // The upper triangle, symmetrized (round-off makes K_e[i][j] ≠ K_e[j][i] in the last bits).
                for j in i..12 {
                    if dofs[j] != usize::MAX {
                        k.add_sym(dofs[i], dofs[j], 0.5 * (ke[i][j] + ke[j][i]));
                    }
                }
            }
        }
        let k = k.try_build()?;
        let factor = LdltFactor::new(&k, Some(vec![1; neq]))?;
        let f = load_vector(mesh, loading);
        let mut x: Vec<f64> = (0..ndof)
            .filter(|&dof| eq[dof] != usize::MAX)
            .map(|dof| f[dof])
            .collect();
        factor.solve_in_place(&mut x);
        let mut u = vec![[0.0; 2]; mesh.nodes.len()];
        for (dof, &e) in eq.iter().enumerate() {
            if e != usize::MAX {
                u[dof / 2][dof % 2] = x[e];
            }
        }
        if let Some(node) = u
            .iter()
            .position(|v| !v[0].is_finite() || !v[1].is_finite())
        {
            return Err(ElasticError::NonFinite { node });
        }
        let energy = 0.5
            * (0..ndof)
                .map(|dof| f[dof] * u[dof / 2][dof % 2])
                .sum::<f64>();
        Ok(Elastic { mesh, d, u, energy })
    }

    /// The mesh solved on.
    pub fn mesh(&self) -> &'m TriMesh {
        self.mesh
    }

    /// Stress (σ_xx, σ_yy, σ_xy) in element `e` at area coordinates `l`.
    pub fn stress_at(&self, e: usize, l: [f64; 3]) -> [f64; 3] {
        let el = &self.mesh.elements[e];
        let (_, g) = self.mesh.triangle(e).p2(l);
        let mut eps = [0.0; 3];
        for a in 0..6 {
            let [ux, uy] = self.u[el[a]];
            eps[0] += g[a][0] * ux;
            eps[1] += g[a][1] * uy;
            eps[2] += g[a][1] * ux + g[a][0] * uy;
        }
        let mut s = [0.0; 3];
        for r in 0..3 {
            s[r] = (0..3).map(|c| self.d[r][c] * eps[c]).sum();
        }
        s
    }

    /// Nodal stresses: the average of the element stresses at each node.
    pub fn recovered_stress(&self) -> Vec<[f64; 3]> {
        recover_stress(self.mesh, &self.d, &self.u)
    }

    /// The opening (u⁺ − u⁻)·n at the start, mid and end node of each crack
    /// edge, n the polyline's left normal: (position along the crack, opening).
    pub fn opening_profile(&self) -> Vec<([f64; 2], f64)> {
        let mut out = Vec::new();
        for (i, e) in self.mesh.crack_edges.iter().enumerate() {
            let (a, b) = (self.mesh.nodes[e.plus[0]], self.mesh.nodes[e.plus[2]]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let n = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
            let first = if i == 0 { 0 } else { 1 };
            for k in first..3 {
                let (p, m) = (self.u[e.plus[k]], self.u[e.minus[k]]);
                let w = (p[0] - m[0]) * n[0] + (p[1] - m[1]) * n[1];
                out.push((self.mesh.nodes[e.plus[k]], w));
            }
        }
        out
    }
}

/// Nodal stresses D ε(u) of the P2 displacement `u`: at each node the
/// average of the stresses of the elements around it (what
/// [`Elastic::recovered_stress`] gives; for a poro-elastic state, the
/// effective stress of its skeleton).
pub fn recover_stress(mesh: &TriMesh, d: &[[f64; 3]; 3], u: &[[f64; 2]]) -> Vec<[f64; 3]> {
    let mut sum = vec![[0.0; 3]; mesh.nodes.len()];
    let mut count = vec![0u32; mesh.nodes.len()];
    for (e, el) in mesh.elements.iter().enumerate() {
        let t = mesh.triangle(e);
        for (a, l) in p2::NODE_AREA_COORDINATES.iter().enumerate() {
            let (_, g) = t.p2(*l);
            let mut eps = [0.0; 3];
            for b in 0..6 {
                let [ux, uy] = u[el[b]];
                eps[0] += g[b][0] * ux;
                eps[1] += g[b][1] * uy;
                eps[2] += g[b][1] * ux + g[b][0] * uy;
            }
            for r in 0..3 {
                sum[el[a]][r] += (0..3).map(|c| d[r][c] * eps[c]).sum::<f64>();
            }
            count[el[a]] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| s.map(|v| v / f64::from(c.max(1))))
        .collect()
}

/// Stress of a P2 nodal field `nodal` at area coordinates `l` of element `e`.
pub fn interpolate(mesh: &TriMesh, nodal: &[[f64; 3]], e: usize, l: [f64; 3]) -> [f64; 3] {
    let (n, _) = p2::shape(l);
    let el = &mesh.elements[e];
    let mut s = [0.0; 3];
    for a in 0..6 {
        for r in 0..3 {
            s[r] += n[a] * nodal[el[a]][r];
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, generate};

    const MATERIAL: Material = Material {
        shear: 0.4,
        nu: 0.25,
    };

    /// The patch test: a uniform stress field (any σ∞ on an uncracked
    /// mesh) is reproduced to round-off.
    #[test]
    fn uniform_stress_is_exact() {
        let sizing = MeshSizing {
            h_tip: 0.05,
            h_crack: 0.1,
            h_far: 0.4,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let domain = CrackedDomain {
            width: 2.0,
            height: 1.5,
            crack: Vec::new(),
        };
        let mesh = generate(&domain, &sizing).unwrap();
        let far_field = [1.0, -0.5, 0.3];
        let loading = Loading {
            far_field,
            crack_pressure: 0.0,
        };
        let sol = Elastic::solve(&mesh, MATERIAL, &loading).unwrap();
        for e in 0..mesh.elements.len() {
            let s = sol.stress_at(e, [0.2, 0.3, 0.5]);
            for r in 0..3 {
                assert!((s[r] - far_field[r]).abs() < 1e-12, "element {e}: {s:?}");
            }
        }
    }

    /// The straight crack along x under σ_xx: exact uniform field, and the
    /// crack does not open.
    #[test]
    fn crack_along_the_load_stays_closed() {
        let sizing = MeshSizing {
            h_tip: 0.02,
            h_crack: 0.05,
            h_far: 0.4,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let domain = CrackedDomain {
            width: 2.0,
            height: 2.0,
            crack: vec![[0.6, 1.0], [1.4, 1.0]],
        };
        let mesh = generate(&domain, &sizing).unwrap();
        let loading = Loading {
            far_field: [1.0, 0.0, 0.0],
            crack_pressure: 0.0,
        };
        let sol = Elastic::solve(&mesh, MATERIAL, &loading).unwrap();
        for e in 0..mesh.elements.len() {
            let s = sol.stress_at(e, [0.6, 0.3, 0.1]);
            assert!((s[0] - 1.0).abs() < 1e-12 && s[1].abs() < 1e-12 && s[2].abs() < 1e-12);
        }
        for (_, w) in sol.opening_profile() {
            assert!(w.abs() < 1e-12);
        }
    }
}
