//! Field transfer from one P2 mesh of a cracked rectangle to another (after
//! a remesh): every node of the new mesh is located in the old mesh
//! ([`Locator`]) and the old fields are evaluated there with the old shape
//! functions: P2 for the displacements (and, for GN22, the velocities and
//! accelerations, [`Transfer::p2`]), P1 on the corners for the pore
//! pressure ([`Transfer::p1`]).
//!
//! Contract:
//! * a field of the old spaces that is one quadratic (u) or linear (p)
//!   polynomial on each side of the crack is transferred exactly (to
//!   round-off): interpolation reproduces the spaces;
//! * crack faces: a new node on a crack face takes the value of its own
//!   side, never an average across the crack. It is located through a probe
//!   point moved off the crack by ε = 10⁻⁶ × its shortest crack edge along
//!   its side's normal (the mean of the left normals of its crack edges,
//!   negated for the minus face), and the old element holding the probe is
//!   evaluated at the node itself (within ε of that element's closure, so
//!   this is the side's one-sided limit; a polynomial on the side is still
//!   reproduced exactly). A tip node (on both faces) and every other node
//!   are located directly;
//! * a node outside the old mesh beyond the locator's tolerance is taken
//!   from the nearest element ([`Locator::nearest`]) if its area
//!   coordinates there are ≥ −10⁻⁶, otherwise refused
//!   ([`TransferError::Outside`]);
//! * an element of the new mesh with the corners of an old one (a kept
//!   element of a local remesh, `numerics::tri::local`) copies the old
//!   element's nodal values exactly (its nodes are given the exact area
//!   coordinates of the old nodes: the identity map); only the other nodes
//!   are interpolated. The P2 traces on the kept boundary and crack edges
//!   are then the old ones bit for bit;
//! * deterministic: the same pair of meshes gives the same locations, so
//!   the same transferred fields bit for bit; the cost is one bucket grid
//!   of the old mesh (O(n)) and one bucket query per new node.

use super::poro::PoroState;
use crate::numerics::tri::local::same_elements;
use crate::numerics::tri::locate::Locator;
use crate::numerics::tri::mesh::TriMesh;
use crate::numerics::tri::p2;

/// Smallest area coordinate accepted from [`Locator::nearest`].
const OUTSIDE_TOL: f64 = 1e-6;

/// Relative offset of a crack-face probe (module docs).
const PROBE_OFFSET: f64 = 1e-6;

/// Why a transfer could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransferError {
    /// A node of the new mesh lies outside the old one.
    #[error("new node {node} at ({x}, {y}) lies outside the old mesh")]
    Outside {
        /// The new node.
        node: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// A field whose length is not the old mesh's.
    #[error("field has {got} values, the old mesh {want}")]
    Length {
        /// The field's length.
        got: usize,
        /// The old mesh's node (P2) or corner (P1) count.
        want: usize,
    },
}

/// Where each node of a new mesh lies in an old one.
#[derive(Debug, Clone)]
pub struct Transfer<'a> {
    old: &'a TriMesh,
    /// For each new node: the old element and the node's area coordinates in it.
    at: Vec<(usize, [f64; 3])>,
    /// The new mesh's corner count (the P1 nodes come first).
    new_corners: usize,
}

/// For each node of `mesh`: the direction off the crack into its face's
/// side (`None`: not on a crack face, or a tip on both) and the shortest
/// crack edge it is on.
fn face_probes(mesh: &TriMesh) -> Vec<Option<([f64; 2], f64)>> {
    let n = mesh.nodes.len();
    // Accumulated normal (into the side), shortest edge, and which faces.
    let mut normal = vec![[0.0f64; 2]; n];
    let mut shortest = vec![f64::INFINITY; n];
    let mut faces = vec![[false; 2]; n];
    for e in &mesh.crack_edges {
        let (a, b) = (mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let left = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
        for (side, nodes, sign) in [(0, e.plus, 1.0), (1, e.minus, -1.0)] {
            for v in nodes {
                normal[v][0] += sign * left[0];
                normal[v][1] += sign * left[1];
                shortest[v] = shortest[v].min(len);
                faces[v][side] = true;
            }
        }
    }
    (0..n)
        .map(|v| {
            let [plus, minus] = faces[v];
            if plus == minus {
                return None;
            }
            let [x, y] = normal[v];
            let len = (x * x + y * y).sqrt();
            (len > 0.0).then(|| ([x / len, y / len], shortest[v]))
        })
        .collect()
}

/// For each node of `new` on an element that reproduces an old one
/// ([`same_elements`]): that old element and the node's exact area
/// coordinates there (a unit vector at a corner, two halves at a mid-side
/// node), so the P2 and P1 evaluations copy the old nodal value bit for bit.
fn exact_locations(old: &TriMesh, new: &TriMesh) -> Vec<Option<(usize, [f64; 3])>> {
    let mut out = vec![None; new.nodes.len()];
    for (e, same) in same_elements(old, new).into_iter().enumerate() {
        let Some(o) = same else { continue };
        let (el, oel) = (&new.elements[e], &old.elements[o]);
        // Old local corner of each new local corner (same position).
        let corner = [0, 1, 2].map(|k| {
            (0..3)
                .find(|&j| old.nodes[oel[j]] == new.nodes[el[k]])
                .expect("same corners")
        });
        for k in 0..3 {
            let mut l = [0.0; 3];
            l[corner[k]] = 1.0;
            out[el[k]].get_or_insert((o, l));
            let [a, b] = p2::EDGE_CORNERS[k];
            let mut l = [0.0; 3];
            l[corner[a]] = 0.5;
            l[corner[b]] = 0.5;
            out[el[3 + k]].get_or_insert((o, l));
        }
    }
    out
}

impl<'a> Transfer<'a> {
    /// Locate every node of `new` in `old` (module docs).
    pub fn new(old: &'a TriMesh, new: &TriMesh) -> Result<Self, TransferError> {
        let loc = Locator::new(old);
        let probes = face_probes(new);
        let exact = exact_locations(old, new);
        let mut at = Vec::with_capacity(new.nodes.len());
        for (node, &x) in new.nodes.iter().enumerate() {
            if let Some(found) = exact[node] {
                at.push(found);
                continue;
            }
            let query = match probes[node] {
                Some((n, len)) => {
                    let eps = PROBE_OFFSET * len;
                    [x[0] + eps * n[0], x[1] + eps * n[1]]
                }
                None => x,
            };
            let found = loc.locate(query).or_else(|| {
                loc.nearest(query)
                    .filter(|(_, l)| l.iter().all(|&v| v >= -OUTSIDE_TOL))
            });
            let Some((e, l)) = found else {
                return Err(TransferError::Outside {
                    node,
                    x: x[0],
                    y: x[1],
                });
            };
            // Evaluate at the node itself (the probe only chose the side).
            let l = if probes[node].is_some() {
                old.triangle(e).area_coordinates(x)
            } else {
                l
            };
            at.push((e, l));
        }
        Ok(Transfer {
            old,
            at,
            new_corners: new.corner_count,
        })
    }

    /// The old element and the area coordinates of new node `n`.
    pub fn location(&self, n: usize) -> (usize, [f64; 3]) {
        self.at[n]
    }

    /// A P2 nodal field of the old mesh (one value per node) on the new mesh's nodes.
    pub fn p2<const D: usize>(&self, field: &[[f64; D]]) -> Result<Vec<[f64; D]>, TransferError> {
        if field.len() != self.old.nodes.len() {
            return Err(TransferError::Length {
                got: field.len(),
                want: self.old.nodes.len(),
            });
        }
        Ok(self
            .at
            .iter()
            .map(|&(e, l)| {
                let el = &self.old.elements[e];
                let (n, _) = p2::shape(l);
                let mut v = [0.0; D];
                for a in 0..6 {
                    for (vd, fd) in v.iter_mut().zip(&field[el[a]]) {
                        *vd += n[a] * fd;
                    }
                }
                v
            })
            .collect())
    }

    /// A P1 field of the old mesh (one value per corner node) on the new mesh's corners.
    pub fn p1(&self, field: &[f64]) -> Result<Vec<f64>, TransferError> {
        if field.len() != self.old.corner_count {
            return Err(TransferError::Length {
                got: field.len(),
                want: self.old.corner_count,
            });
        }
        Ok(self.at[..self.new_corners]
            .iter()
            .map(|&(e, l)| {
                let el = &self.old.elements[e];
                (0..3).map(|k| l[k] * field[el[k]]).sum()
            })
            .collect())
    }

    /// A poro-elastic state of the old mesh on the new one: u by P2, p by P1.
    pub fn state(&self, s: &PoroState) -> Result<PoroState, TransferError> {
        Ok(PoroState {
            u: self.p2(&s.u)?,
            p: self.p1(&s.p)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, generate};
    use rand::RngExt;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    fn sizing(h_tip: f64, h_far: f64, grading: f64) -> MeshSizing {
        MeshSizing {
            h_tip,
            h_crack: 2.5 * h_tip,
            h_far,
            grading,
            min_angle_deg: 25.0,
        }
    }

    /// A quadratic vector field and a linear scalar field.
    fn quad(x: [f64; 2], c: f64) -> [f64; 2] {
        [
            c + 0.3 * x[0] - 1.2 * x[1] + 0.7 * x[0] * x[0] - 0.4 * x[0] * x[1] + 0.2 * x[1] * x[1],
            -0.5 * c + 1.1 * x[0] + 0.6 * x[1] - 0.3 * x[0] * x[0] + 0.9 * x[0] * x[1]
                - 0.8 * x[1] * x[1],
        ]
    }

    fn lin(x: [f64; 2], c: f64) -> f64 {
        c - 2.0 * x[0] + 0.5 * x[1]
    }

    /// The largest deviation of the transferred P2 and P1 fields from the
    /// polynomials `u_of`, `p_of` (evaluated per new node), relative to 1.
    fn transfer_error(
        old: &TriMesh,
        new: &TriMesh,
        u_of: impl Fn(&TriMesh, usize) -> [f64; 2],
        p_of: impl Fn(&TriMesh, usize) -> f64,
    ) -> f64 {
        let t = Transfer::new(old, new).unwrap();
        let u_old: Vec<[f64; 2]> = (0..old.nodes.len()).map(|n| u_of(old, n)).collect();
        let p_old: Vec<f64> = (0..old.corner_count).map(|n| p_of(old, n)).collect();
        let u = t.p2(&u_old).unwrap();
        let p = t.p1(&p_old).unwrap();
        let mut worst = 0.0f64;
        for n in 0..new.nodes.len() {
            let want = u_of(new, n);
            worst = worst.max((u[n][0] - want[0]).abs().max((u[n][1] - want[1]).abs()));
            if n < new.corner_count {
                worst = worst.max((p[n] - p_of(new, n)).abs());
            }
        }
        worst
    }

    /// Quadratic u and linear p (continuous across the crack, so also at
    /// the tips) transfer exactly between two different meshes of the
    /// same kinked crack.
    #[test]
    fn fields_in_the_spaces_transfer_exactly() {
        let domain = CrackedDomain {
            width: 3.0,
            height: 2.0,
            crack: vec![[0.8, 0.9], [1.5, 1.0], [2.2, 1.4]],
        };
        let old = generate(&domain, &sizing(0.03, 0.4, 0.3)).unwrap();
        let new = generate(&domain, &sizing(0.037, 0.33, 0.25)).unwrap();
        assert_ne!(old.nodes.len(), new.nodes.len());
        let err = transfer_error(
            &old,
            &new,
            |m, n| quad(m.nodes[n], 0.0),
            |m, n| lin(m.nodes[n], 0.0),
        );
        assert!(err < 1e-12, "error {err:e}");
    }

    /// Side of node n of a mesh split by the polyline `crack` (x-monotone):
    /// its face's side on the crack, above (+1) or below (−1) elsewhere.
    fn side(m: &TriMesh, crack: &[[f64; 2]], n: usize) -> f64 {
        for e in &m.crack_edges {
            if e.plus.contains(&n) {
                return 1.0;
            }
            if e.minus.contains(&n) {
                return -1.0;
            }
        }
        let x = m.nodes[n];
        let s = crack
            .windows(2)
            .find(|s| x[0] >= s[0][0] && x[0] <= s[1][0])
            .expect("x-monotone crack across the domain");
        let t = (x[0] - s[0][0]) / (s[1][0] - s[0][0]);
        let yc = s[0][1] + t * (s[1][1] - s[0][1]);
        assert!(
            (x[1] - yc).abs() > 1e-9,
            "node {n} on the crack but on no face"
        );
        if x[1] > yc { 1.0 } else { -1.0 }
    }

    /// A crack across the whole rectangle splits it in two; a field made of
    /// one quadratic (linear) polynomial per side is in the spaces, and its
    /// transfer keeps each face's own value (an average across the crack
    /// would be off by the jump, here of order 1).
    #[test]
    fn crack_faces_keep_their_side() {
        let crack = vec![[0.0, 0.9], [1.5, 1.0], [3.0, 1.3]];
        let domain = CrackedDomain {
            width: 3.0,
            height: 2.0,
            crack: crack.clone(),
        };
        let old = generate(&domain, &sizing(0.05, 0.4, 0.3)).unwrap();
        let new = generate(&domain, &sizing(0.043, 0.3, 0.35)).unwrap();
        assert!(old.tips.is_empty() && !old.crack_edges.is_empty());
        let err = transfer_error(
            &old,
            &new,
            |m, n| quad(m.nodes[n], side(m, &crack, n)),
            |m, n| lin(m.nodes[n], side(m, &crack, n)),
        );
        assert!(err < 1e-12, "error {err:e}");
    }

    /// Random crack and sizes from a seeded stream: the transfer is exact
    /// on the spaces, and two transfers of a random field agree bit for bit.
    #[test]
    fn a_random_mesh_pair_is_handled_deterministically() {
        let mut rng = Pcg64::seed_from_u64(23);
        for _ in 0..3 {
            let a = [rng.random_range(0.5..1.4), rng.random_range(0.5..1.5)];
            let b = [rng.random_range(1.6..2.5), rng.random_range(0.5..1.5)];
            let domain = CrackedDomain {
                width: 3.0,
                height: 2.0,
                crack: vec![a, b],
            };
            let mut size = || {
                sizing(
                    rng.random_range(0.02..0.06),
                    rng.random_range(0.2..0.5),
                    rng.random_range(0.2..0.4),
                )
            };
            let (s_old, s_new) = (size(), size());
            let old = generate(&domain, &s_old).unwrap();
            let new = generate(&domain, &s_new).unwrap();
            let err = transfer_error(
                &old,
                &new,
                |m, n| quad(m.nodes[n], 0.5),
                |m, n| lin(m.nodes[n], 0.5),
            );
            assert!(err < 1e-12, "error {err:e}");
            let field: Vec<[f64; 2]> = (0..old.nodes.len())
                .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
                .collect();
            let one = Transfer::new(&old, &new).unwrap().p2(&field).unwrap();
            let two = Transfer::new(&old, &new).unwrap().p2(&field).unwrap();
            assert!(
                one.iter()
                    .zip(&two)
                    .all(|(x, y)| x[0].to_bits() == y[0].to_bits()
                        && x[1].to_bits() == y[1].to_bits())
            );
        }
    }

    /// Energies of verification 5 (issue 23) at one refinement (docs/validation-crack-path.md).
    #[derive(Debug, Clone, Copy)]
    struct RemeshEnergy {
        /// Elements of mesh A and of mesh B.
        elements: [usize; 2],
        /// E on A after step n + 1.
        e_a: f64,
        /// E on B after step n + 1 from the transferred state n.
        e_transfer: f64,
        /// E on B after step n + 1 with the whole history on B.
        e_native: f64,
        /// E on A at step n, and on B after the Δt = 0 re-equilibration of the transferred state n.
        e_undrained: [f64; 2],
    }

    /// A cracked 2 × 2 rectangle consolidating under a far-field tension
    /// σ₀ on its drained top (rollers on the bottom and the left, the right
    /// side traction-free, all but the top impervious; traction-free,
    /// impervious crack faces), the rock of the Terzaghi set 2. Mesh A at
    /// sizes `scale` × (h_tip, h_crack, h_far) = (0.02, 0.05, 0.25), mesh B
    /// at 1.13 × those (another triangulation of the same geometry). A first
    /// undrained step of 10⁻⁶ t_c, then ΔT_v = 0.01 (t_c = H²/c) up to step
    /// n (T_v = 0.05); step n + 1 is solved on A, on B from A's state n
    /// transferred, and on B from B's own history.
    fn remesh_energy(scale: f64) -> RemeshEnergy {
        remesh_energy_with(scale, false)
    }

    /// [`remesh_energy`] with mesh B the LOCAL remesh of A around its two
    /// tips (`local`: A with the crack's fixed stations, B by
    /// `remesh_around` at radius 0.15, its old vertices within 0.075 of a
    /// tip removed and the patch refined again).
    fn remesh_energy_with(scale: f64, local: bool) -> RemeshEnergy {
        use super::super::poro::{
            Boundary, PoroMaterial, PoroSystem, PressureCondition, SideCondition,
        };
        let material = PoroMaterial {
            shear: 5e9,
            nu: 0.2,
            biot_coefficient: 0.8,
            biot_modulus: 2e10,
            mobility: 1e-15,
            density: 2400.0,
        };
        let sigma0 = 2e6;
        let domain = CrackedDomain {
            width: 2.0,
            height: 2.0,
            crack: vec![[0.7, 0.9], [1.0, 1.0], [1.3, 1.15]],
        };
        let sizes = |f: f64| MeshSizing {
            h_tip: 0.02 * f,
            h_crack: 0.05 * f,
            h_far: 0.25 * f,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let roller = |d: usize| {
            let mut s = SideCondition::FREE;
            s.displacement[d] = Some(0.0);
            s
        };
        let boundary = Boundary {
            bottom: roller(1),
            left: roller(0),
            right: SideCondition::FREE,
            top: SideCondition {
                traction: [0.0, sigma0],
                pressure: PressureCondition::Prescribed(0.0),
                ..SideCondition::FREE
            },
        };
        let (mesh_a, mesh_b) = if local {
            use crate::numerics::tri::local::{RemeshKind, remesh_around};
            use crate::numerics::tri::mesh::{generate_subdivided, subdivide_segment};
            let s = sizes(scale);
            let stations: Vec<Vec<[f64; 2]>> = domain
                .crack
                .windows(2)
                .map(|w| subdivide_segment(w[0], w[1], &s))
                .collect();
            let a = generate_subdivided(&domain, &stations, &[], &s).unwrap();
            let tips: Vec<[f64; 2]> = a.tips.iter().map(|t| t.point).collect();
            let r = remesh_around(&a, &domain, &stations, &s, &tips, 0.15).unwrap();
            assert!(matches!(r.kind, RemeshKind::Local { .. }), "{:?}", r.kind);
            (a, r.mesh)
        } else {
            (
                generate(&domain, &sizes(scale)).unwrap(),
                generate(&domain, &sizes(1.13 * scale)).unwrap(),
            )
        };
        let kv = material.constrained_modulus();
        let a = material.biot_coefficient;
        let c = material.mobility / (a * a / kv + material.storage());
        let t_c = 4.0 / c;
        let steps: Vec<f64> = std::iter::once(1e-6 * t_c)
            .chain(std::iter::repeat_n(0.01 * t_c, 6))
            .collect();
        let run = |mesh: &TriMesh, n: usize| {
            let mut sys = PoroSystem::new(mesh, material, &boundary).unwrap();
            let mut s = PoroState::zeros(mesh);
            for &dt in &steps[..n] {
                s = sys.step(&s, dt).unwrap();
            }
            s
        };
        let n = steps.len() - 1;
        let dt = steps[n];
        let mut sys_a = PoroSystem::new(&mesh_a, material, &boundary).unwrap();
        let mut sys_b = PoroSystem::new(&mesh_b, material, &boundary).unwrap();
        let a_n = run(&mesh_a, n);
        let a_next = sys_a.step(&a_n, dt).unwrap();
        let t = Transfer::new(&mesh_a, &mesh_b).unwrap();
        let b_n = t.state(&a_n).unwrap();
        let b_next = sys_b.step(&b_n, dt).unwrap();
        let b_native = run(&mesh_b, n + 1);
        let b_undrained = sys_b.step(&b_n, 0.0).unwrap();
        RemeshEnergy {
            elements: [mesh_a.elements.len(), mesh_b.elements.len()],
            e_a: sys_a.energy(&a_next),
            e_transfer: sys_b.energy(&b_next),
            e_native: sys_b.energy(&b_native),
            e_undrained: [sys_a.energy(&a_n), sys_b.energy(&b_undrained)],
        }
    }

    fn relative(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// Verification 5 of issue 23: remeshing the same geometry with no
    /// advance, transferring the state and re-solving the step changes
    /// Biot's free energy ½uᵀKu + ½pᵀSp by less than 10⁻³ relative.
    #[test]
    fn remeshing_without_advance_keeps_the_energy() {
        let r = remesh_energy(1.0);
        let d_transfer = relative(r.e_transfer, r.e_a);
        let d_native = relative(r.e_native, r.e_a);
        let d_undrained = relative(r.e_undrained[1], r.e_undrained[0]);
        eprintln!(
            "{r:?}: transfer {d_transfer:.2e}, native {d_native:.2e}, undrained {d_undrained:.2e}"
        );
        assert!(d_transfer < 1e-3, "{d_transfer}");
        assert!(d_undrained < 1e-3, "{d_undrained}");
    }

    /// Verification 5 with the local remesh: mesh B is A remeshed around
    /// its tips (the rest of A kept, copied exactly by the transfer); the
    /// energy after the re-solved step and after the Δt = 0
    /// re-equilibration is within 10⁻³ of A's, as for the global remesh
    /// (the same bound and reason: the transfer's interpolation error is
    /// second order in h where the mesh changed, here only in the patch).
    #[test]
    fn local_remeshing_without_advance_keeps_the_energy() {
        let r = remesh_energy_with(1.0, true);
        let d_transfer = relative(r.e_transfer, r.e_a);
        let d_undrained = relative(r.e_undrained[1], r.e_undrained[0]);
        eprintln!("{r:?}: transfer {d_transfer:.2e}, undrained {d_undrained:.2e}");
        assert!(d_undrained > 0.0, "the patch was remeshed");
        assert!(d_transfer < 1e-3, "{d_transfer}");
        assert!(d_undrained < 1e-3, "{d_undrained}");
    }

    /// After a local remesh the transfer is the identity on the kept
    /// elements: a random field's values at their nodes are the old nodal
    /// values bit for bit (P2 and P1), and quadratic/linear fields are
    /// still transferred exactly everywhere.
    #[test]
    fn a_local_remesh_transfers_kept_elements_exactly() {
        use crate::numerics::tri::local::{RemeshKind, RemeshMode, remesh};
        use crate::numerics::tri::mesh::{generate_subdivided, subdivide_segment};
        let s = sizing(0.02, 0.4, 0.2);
        let crack = vec![[1.0, 0.9], [1.5, 1.0], [2.0, 1.1]];
        let stations: Vec<Vec<[f64; 2]>> = crack
            .windows(2)
            .map(|w| subdivide_segment(w[0], w[1], &s))
            .collect();
        let d0 = CrackedDomain {
            width: 3.0,
            height: 2.0,
            crack: crack.clone(),
        };
        let old = generate_subdivided(&d0, &stations, &[], &s).unwrap();
        let end = [2.15, 1.2];
        let mut d1 = d0.clone();
        d1.crack.push(end);
        let mut st1 = stations.clone();
        st1.push(subdivide_segment(crack[2], end, &s));
        let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.3).unwrap();
        assert!(matches!(r.kind, RemeshKind::Local { .. }), "{:?}", r.kind);
        let new = &r.mesh;
        let mut rng = Pcg64::seed_from_u64(7);
        let u: Vec<[f64; 2]> = (0..old.nodes.len())
            .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
            .collect();
        let p: Vec<f64> = (0..old.corner_count)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let t = Transfer::new(&old, new).unwrap();
        let (u_new, p_new) = (t.p2(&u).unwrap(), t.p1(&p).unwrap());
        let mut checked = 0;
        for (e, k) in r.kept.iter().enumerate() {
            let Some(o) = *k else { continue };
            for &n in &new.elements[e] {
                let m = old.elements[o]
                    .iter()
                    .copied()
                    .find(|&m| old.nodes[m] == new.nodes[n])
                    .unwrap();
                assert_eq!(u_new[n].map(f64::to_bits), u[m].map(f64::to_bits));
                if n < new.corner_count {
                    assert_eq!(p_new[n].to_bits(), p[m].to_bits());
                }
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        let err = transfer_error(
            &old,
            new,
            |m, n| quad(m.nodes[n], 0.0),
            |m, n| lin(m.nodes[n], 0.0),
        );
        assert!(err < 1e-12, "error {err:e}");
    }

    /// The saturated handler with `crack_path.mesh.remesh = "local"`:
    /// issue 23's verification 4 (the boundary inflow equals the change of
    /// the fluid content within 10⁻⁶ relative after every solve, through
    /// the remeshes inside a step) for both constituent sets of the
    /// global-remesh test in model.rs, with at least two local remeshes and
    /// no `Changed` fallback. Measured: 3 of 4 remeshes after the first mesh
    /// local for the incompressible set, 4 of 4 for the compressible one.
    /// The incompressible set's fourth falls back with `Quality(18.07°)`:
    /// its first attempt's bad element (15.9°, at a loop vertex) grows the
    /// patch and removes a retained old vertex; the second attempt's is a
    /// triangle on a new crack edge (0.011 long) whose third corner is a
    /// vertex the patch's refinement put 0.0047 from the edge's other end,
    /// so no corner is an old vertex to move or remove and the crack edge
    /// cannot be split (the global mesh it falls back to reaches 22.7°).
    #[test]
    fn local_remeshing_keeps_the_fluid_balance() {
        use super::super::CrackPathConfig;
        use super::super::config::RemeshChoice;
        use super::super::model::CrackPath;
        use crate::kernel::rng::{Stream, stream};
        use crate::kernel::{CascadeConfig, Kernel};
        use crate::numerics::tri::local::{Fallback, RemeshKind};
        use crate::solvers::SolverConfig;
        for compressible in [false, true] {
            let text = crate::scenario::builtin("crack_path_saturated").unwrap();
            let sc = crate::scenario::Scenario::from_toml(text, "built-in").unwrap();
            let SolverConfig::CrackPath(mut cfg) = sc.solver.clone() else {
                panic!("a crack-path scenario")
            };
            let cfg: &mut CrackPathConfig = &mut cfg;
            cfg.max_advances = 8;
            cfg.mesh.remesh = RemeshChoice::Local;
            if compressible {
                let s = cfg.saturated.as_mut().unwrap();
                s.biot_modulus = Some(1e10);
                s.biot_coefficient = 0.8;
            }
            cfg.validate().unwrap();
            let mut model = CrackPath::new(cfg.setup());
            let mut kernel = Kernel::new(CascadeConfig::default(), sc.drive());
            let mut ticks = Vec::new();
            kernel
                .run(&mut model, &mut stream(1, Stream::Rupture), &mut ticks)
                .unwrap();
            let kinds = model.remesh_kinds();
            let local = kinds
                .iter()
                .filter(|k| matches!(k, RemeshKind::Local { .. }))
                .count();
            let worst = model
                .fluid_balance()
                .iter()
                .map(|b| b.imbalance)
                .fold(0.0, f64::max);
            eprintln!(
                "compressible {compressible}: {} remeshes ({local} local: {:?}), {} solves, worst imbalance {worst:.2e}",
                kinds.len(),
                kinds.iter().map(|k| k.label()).collect::<Vec<_>>(),
                model.fluid_balance().len()
            );
            // No kept element changed (the `Changed` fallback of a loop
            // piece coarser than the new size field is gone).
            assert!(local >= 2, "{local} local remeshes");
            assert!(
                !kinds.contains(&RemeshKind::Fallback(Fallback::Changed)),
                "{kinds:?}"
            );
            assert!(worst < 1e-6, "{worst}");
        }
    }

    /// The dry kink run (the built-in `crack_path_kink`, β = 45°) with the
    /// local remesh: the first kink at each tip within 3° of Erdogan &
    /// Sih's −53.13° (issue 23, verification 2: the tip rule's bias at r_c
    /// is below 3°), every advance point within Δs/10 of the global
    /// remesh's run (the meshes differ only where the local patch differs
    /// from a global mesh; measured below), at least one remesh local, and
    /// two local runs identical (determinism).
    #[test]
    fn the_kink_run_with_local_remeshing() {
        use super::super::config::RemeshChoice;
        use super::super::model::CrackPath;
        use super::super::tip;
        use crate::kernel::rng::{Stream, stream};
        use crate::kernel::{CascadeConfig, Kernel};
        use crate::numerics::tri::local::RemeshKind;
        use crate::solvers::SolverConfig;
        let run = |choice: RemeshChoice| {
            let text = crate::scenario::builtin("crack_path_kink").unwrap();
            let sc = crate::scenario::Scenario::from_toml(text, "built-in").unwrap();
            let SolverConfig::CrackPath(mut cfg) = sc.solver.clone() else {
                panic!("a crack-path scenario")
            };
            cfg.mesh.remesh = choice;
            let mut model = CrackPath::new(cfg.setup());
            let mut kernel = Kernel::new(CascadeConfig::default(), sc.drive());
            let mut ticks = Vec::new();
            kernel
                .run(&mut model, &mut stream(1, Stream::Rupture), &mut ticks)
                .unwrap();
            (ticks, model)
        };
        let (ticks, local) = run(RemeshChoice::Local);
        let (again, _) = run(RemeshChoice::Local);
        assert_eq!(ticks, again, "deterministic");
        let (_, global) = run(RemeshChoice::Global);
        let kinds: Vec<String> = local.remesh_kinds().iter().map(|k| k.label()).collect();
        let n_local = local
            .remesh_kinds()
            .iter()
            .filter(|k| matches!(k, RemeshKind::Local { .. }))
            .count();
        let es = tip::erdogan_sih(1.0).to_degrees();
        let worst = local
            .path()
            .iter()
            .zip(global.path())
            .map(|(a, b)| {
                ((a.point[0] - b.point[0]).powi(2) + (a.point[1] - b.point[1]).powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        eprintln!("remeshes {kinds:?}; largest path difference {worst:.2e} m");
        for k in 0..2 {
            let first = local.path().iter().find(|a| a.tip == k).unwrap();
            let g = global.path().iter().find(|a| a.tip == k).unwrap();
            eprintln!(
                "tip {k}: first kink local {:.3}°, global {:.3}°, Erdogan–Sih {es:.3}°",
                first.kink.to_degrees(),
                g.kink.to_degrees()
            );
            assert!((first.kink.to_degrees() - es).abs() < 3.0);
        }
        assert_eq!(local.path().len(), global.path().len());
        assert!(worst < 0.2 / 10.0, "{worst}");
        assert!(n_local >= 1, "{kinds:?}");
    }

    /// The cost of one remesh + transfer against one solve at the KGD
    /// built-in's mesh size (the fixed-path KGD mesh of hydraulic.rs: a
    /// 300 m square, an 8 m centre crack, h_tip = h_crack = 0.2 m,
    /// h_far = 20 m, grading 0.3), after an advance of Δs = 0.4 m at one
    /// tip: global and local remesh, each with the transfer of a poro
    /// state, against one backward-Euler Biot step on the new mesh (system
    /// assembly, factorization and solve, `PoroSystem::step`). Wall clocks
    /// are the best of 3 in one run, printed as ratios to the solve, with
    /// the operation counts (elements made, nodes interpolated or copied).
    /// `cargo test --release --lib remesh_cost_table -- --ignored --nocapture`.
    #[test]
    #[ignore = "prints the remesh-cost table of docs/performance.md"]
    fn remesh_cost_table() {
        use super::super::poro::{
            Boundary, PoroMaterial, PoroSystem, PressureCondition, SideCondition,
        };
        use crate::numerics::tri::local::{RemeshKind, RemeshMode, remesh};
        use crate::numerics::tri::mesh::{generate_subdivided, subdivide_segment};
        use std::time::Instant;
        let (width, c, half, ds) = (300.0, 150.0, 4.0, 0.4);
        let sizing = MeshSizing {
            h_tip: 0.2,
            h_crack: 0.2,
            h_far: 20.0,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        let crack = vec![[c - half, c], [c, c], [c + half, c]];
        let stations: Vec<Vec<[f64; 2]>> = crack
            .windows(2)
            .map(|w| subdivide_segment(w[0], w[1], &sizing))
            .collect();
        let d0 = CrackedDomain {
            width,
            height: width,
            crack: crack.clone(),
        };
        let old = generate_subdivided(&d0, &stations, &[], &sizing).unwrap();
        let end = [c + half + ds, c];
        let mut d1 = d0.clone();
        d1.crack.push(end);
        let mut st1 = stations.clone();
        st1.push(subdivide_segment(crack[2], end, &sizing));
        let material = PoroMaterial {
            shear: 6e9,
            nu: 0.2,
            biot_coefficient: 1.0,
            biot_modulus: f64::INFINITY,
            mobility: 1e-18,
            density: 2400.0,
        };
        let side = SideCondition {
            displacement: [Some(0.0), Some(0.0)],
            pressure: PressureCondition::Prescribed(0.0),
            ..SideCondition::FREE
        };
        let boundary = Boundary {
            bottom: side,
            right: side,
            top: side,
            left: side,
        };
        let mut rng = Pcg64::seed_from_u64(3);
        let state = PoroState {
            u: (0..old.nodes.len())
                .map(|_| [rng.random_range(-1e-4..1e-4), rng.random_range(-1e-4..1e-4)])
                .collect(),
            p: (0..old.corner_count)
                .map(|_| rng.random_range(0.0..1e5))
                .collect(),
        };
        let best = |f: &mut dyn FnMut()| {
            (0..3)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut meshes = Vec::new();
        let mut rows = Vec::new();
        for mode in [RemeshMode::Global, RemeshMode::Local] {
            let mut made = None;
            let t_mesh = best(&mut || {
                made = Some(
                    remesh(
                        Some(&old),
                        &d1,
                        &st1,
                        &old.boundary_vertices(),
                        &sizing,
                        mode,
                        2.0 * ds,
                    )
                    .unwrap(),
                );
            });
            let r = made.unwrap();
            let mut moved = None;
            let t_transfer = best(&mut || {
                let t = Transfer::new(&old, &r.mesh).unwrap();
                moved = Some(t.state(&state).unwrap());
            });
            let copied = exact_locations(&old, &r.mesh)
                .iter()
                .filter(|x| x.is_some())
                .count();
            let kind = match r.kind {
                RemeshKind::Local { patch, new, .. } => {
                    format!("local ({patch} → {new} patch elements)")
                }
                k => k.label(),
            };
            rows.push((
                kind,
                r.mesh.elements.len(),
                r.mesh.nodes.len(),
                copied,
                t_mesh,
                t_transfer,
            ));
            meshes.push(r.mesh);
        }
        let mesh = &meshes[1];
        let t_solve = best(&mut || {
            let mut sys = PoroSystem::new(mesh, material, &boundary).unwrap();
            let s0 = PoroState::zeros(mesh);
            let _ = sys.step(&s0, 0.2).unwrap();
        });
        eprintln!(
            "old mesh {} elements; one Biot step (build + factorize + solve) on the new mesh: {:.3} s",
            old.elements.len(),
            t_solve
        );
        eprintln!(
            "| remesh | elements | nodes | nodes copied | remesh / solve | transfer / solve | (remesh + transfer) / solve |"
        );
        eprintln!("|---|---|---|---|---|---|---|");
        for (kind, elements, nodes, copied, t_mesh, t_transfer) in rows {
            eprintln!(
                "| {kind} | {elements} | {nodes} | {copied} | {:.3} | {:.3} | {:.3} |",
                t_mesh / t_solve,
                t_transfer / t_solve,
                (t_mesh + t_transfer) / t_solve
            );
        }
    }

    /// The table of docs/validation-crack-path.md: `cargo test --release
    /// --lib remesh_energy_table -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn remesh_energy_table() {
        for scale in [1.0, 0.5] {
            let r = remesh_energy(scale);
            eprintln!(
                "| {scale} | {} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
                r.elements[0],
                r.elements[1],
                relative(r.e_transfer, r.e_a),
                relative(r.e_native, r.e_a),
                relative(r.e_transfer, r.e_native),
                relative(r.e_undrained[1], r.e_undrained[0]),
            );
        }
    }
}
