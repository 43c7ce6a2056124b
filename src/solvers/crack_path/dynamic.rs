//! GN22 dynamics of the P2/P1 Biot u–p continuum ([`super::poro`]) on a
//! cracked triangle mesh: the time scheme of the paper's dynamic cases (§4,
//! Fig. 15; PHYSICS.md §3), for the crack-path solver's dynamic analysis.
//!
//! Semi-discrete balance laws (PHYSICS.md §2 L1–L3 with inertia, §3):
//!
//! ```text
//! M ü + K u − Q p = s f_u,        Qᵀ u̇ + S ṗ + H p = s f_p
//! ```
//!
//! with M the consistent mass of the mixture (ρ, [`super::poro::element_mass`]),
//! K, Q, S, H and the boundary data f_u, f_p, ū, p̄ of [`PoroSystem`], all
//! boundary data scaled by the drive's load s at t_{n+1}.
//!
//! Time scheme: GN22 for u ([`crate::numerics::gn22`], (G1)–(G3)); the
//! fluid balance integrated over the step by backward Euler in the fluid
//! content, as in the quasi-static step:
//!
//! ```text
//! u̇_{n+1} = ȧ̂ + c_C u_{n+1},  ü_{n+1} = ä̂ + c_M u_{n+1}    (G2, correctors)
//! Qᵀ(u_{n+1} − uₙ) + S (p_{n+1} − pₙ) + Δt H p_{n+1} = Δt s f_p
//! c_M = 2/(β₂Δt²),  c_C = 2β₁/(β₂Δt)
//! ```
//!
//! in the quasi-definite form of the quasi-static step with p = σ p̂ (σ =
//! the shear modulus), which it extends by the inertia c_M M:
//!
//! ```text
//! [ c_M M + K    −σ Q          ] [u_{n+1}]   [ s f_u − M ä̂                       ]
//! [ −σ Qᵀ        −σ² (S + ΔtH) ] [p̂_{n+1}] = [ σ (−Δt s f_p − Qᵀ uₙ − S pₙ)       ]
//! ```
//!
//! (prescribed u and p moved to the right-hand side). The cohesive FEM's
//! dynamic step collocates the fluid balance at t_{n+1} with the GN22
//! velocity instead, Qᵀ u̇_{n+1} + H p = f_p (`cohesive::system`, w = ȧ̂);
//! that conserves the fluid content only for β₁ = ½ (the GN22 increment
//! u_{n+1} − uₙ equals Δt[(1 − β₁)u̇ₙ + β₁u̇_{n+1}] only then). The content
//! form here keeps it for every β₁, which the crack-path solver's mass
//! balance through remeshings needs (issue 23, verification 4). Two
//! properties follow (tested below):
//! * the fluid content Qᵀu + Sp changes in a step by exactly Δt (s f_p − H p):
//!   node by node, to round-off, for any β₁, β₂;
//! * with no flow (H = 0) the content fixes p = p₀ − S⁻¹Qᵀ(u − u₀), so the
//!   displacements see the undrained stiffness K + Q S⁻¹ Qᵀ, and β₁ = β₂ = ½
//!   (the trapezoidal rule) conserves the energy ½u̇ᵀMu̇ + ½uᵀKu + ½pᵀSp −
//!   s f_uᵀu to round-off while the load is constant; β₁ > ½ damps the high
//!   frequencies (first order), as in the lattice and the cohesive FEM.
//!
//! The matrix depends on Δt and the mesh only (`PoroSystem::step_matrix`
//! with the inertia): it is factored once per
//! [`PoroDynamics`] (a remesh builds a new one; the state goes over with
//! [`DynState::transfer`]).

use super::poro::{PoroError, PoroState, PoroSystem};
use super::transfer::{Transfer, TransferError};
use crate::numerics::gn22::{Gn22, Gn22Error};
use crate::numerics::sparse::{FactorError, LdltFactor};
use crate::numerics::tri::mesh::TriMesh;
use crate::solvers::cohesive::system::{mul_add, mul_t_add};

/// Why a dynamic step could not be set up or taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// β₁, β₂ or Δt outside GN22's bounds.
    #[error(transparent)]
    Gn22(#[from] Gn22Error),
    /// The state does not fit the mesh, or the system is not valid.
    #[error(transparent)]
    Poro(#[from] PoroError),
    /// The step matrix could not be factored, or the solve is not finite.
    #[error("dynamic step matrix: {0}")]
    Factor(#[from] FactorError),
}

/// Displacements, velocities and accelerations (every node) and pore
/// pressures (corner nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct DynState {
    /// Nodal displacements u.
    pub u: Vec<[f64; 2]>,
    /// Nodal velocities u̇.
    pub v: Vec<[f64; 2]>,
    /// Nodal accelerations ü.
    pub a: Vec<[f64; 2]>,
    /// Pore pressure p at the corner nodes.
    pub p: Vec<f64>,
}

impl DynState {
    /// At rest in the reference state (zero fields) on `mesh`.
    pub fn at_rest(mesh: &TriMesh) -> Self {
        let n = mesh.nodes.len();
        DynState {
            u: vec![[0.0; 2]; n],
            v: vec![[0.0; 2]; n],
            a: vec![[0.0; 2]; n],
            p: vec![0.0; mesh.corner_count],
        }
    }

    /// Its fields fit `mesh` (u, u̇, ü on every node, p on the corners), else
    /// [`PoroError::StateSize`].
    pub fn check_size(&self, mesh: &TriMesh) -> Result<(), PoroError> {
        let nodes = mesh.nodes.len();
        if self.u.len() != nodes
            || self.v.len() != nodes
            || self.a.len() != nodes
            || self.p.len() != mesh.corner_count
        {
            return Err(PoroError::StateSize {
                nodes: self.u.len(),
                pressures: self.p.len(),
                mesh_nodes: nodes,
                mesh_corners: mesh.corner_count,
            });
        }
        Ok(())
    }

    /// The displacements and pressures alone.
    pub fn poro(&self) -> PoroState {
        PoroState {
            u: self.u.clone(),
            p: self.p.clone(),
        }
    }

    /// All four fields onto a new mesh (P2: u, u̇, ü; P1: p).
    pub fn transfer(&self, t: &Transfer<'_>) -> Result<DynState, TransferError> {
        Ok(DynState {
            u: t.p2(&self.u)?,
            v: t.p2(&self.v)?,
            a: t.p2(&self.a)?,
            p: t.p1(&self.p)?,
        })
    }
}

fn flat(x: &[[f64; 2]]) -> Vec<f64> {
    x.iter().flatten().copied().collect()
}

fn pairs(x: &[f64]) -> Vec<[f64; 2]> {
    x.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The GN22 step of a [`PoroSystem`] for one Δt, factored.
pub struct PoroDynamics<'s, 'm> {
    sys: &'s PoroSystem<'m>,
    gn22: Gn22,
    factor: LdltFactor,
}

impl<'s, 'm> PoroDynamics<'s, 'm> {
    /// Assemble and factor the step matrix of the module docs.
    pub fn new(sys: &'s PoroSystem<'m>, gn22: Gn22) -> Result<Self, DynamicsError> {
        gn22.validate()?;
        let a = sys.step_matrix(gn22.mass_coefficient(), gn22.dt)?;
        let factor = LdltFactor::new(&a, Some(sys.pivot_signs()))?;
        Ok(PoroDynamics { sys, gn22, factor })
    }

    /// The integrator's parameters.
    pub fn gn22(&self) -> Gn22 {
        self.gn22
    }

    /// One step from `prev` to t_{n+1}, the boundary data scaled by `load`
    /// (module docs).
    pub fn step(&self, prev: &DynState, load: f64) -> Result<DynState, DynamicsError> {
        let sys = self.sys;
        let mesh = sys.mesh();
        prev.check_size(mesh)?;
        let d = sys.dofs();
        let (f_u, f_p) = (sys.forces(), sys.inflow());
        let (nu_raw, np_raw) = (d.u.len(), d.p.len());
        let g = &self.gn22;
        let (c_m, dt) = (g.mass_coefficient(), g.dt);
        // Predictors (G2).
        let (un, vn, an) = (flat(&prev.u), flat(&prev.v), flat(&prev.a));
        let (mut v_hat, mut a_hat) = (vec![0.0; nu_raw], vec![0.0; nu_raw]);
        g.predict(&un, &vn, &an, &mut v_hat, &mut a_hat);
        // Prescribed values ū, p̄ at t_{n+1} (zero at free DOFs).
        let (ubar, pbar) = sys.prescribed_values(load);
        // r_u = s f_u − M (ä̂ + c_M ū) − K ū + Q p̄.
        let mut ru: Vec<f64> = f_u.iter().map(|f| load * f).collect();
        let z: Vec<f64> = a_hat.iter().zip(&ubar).map(|(a, b)| a + c_m * b).collect();
        let mut mz = vec![0.0; nu_raw];
        sys.mass().mul_vec(&z, &mut mz);
        let mut ku = vec![0.0; nu_raw];
        sys.stiffness().mul_vec(&ubar, &mut ku);
        mul_add(sys.coupling(), &pbar, &mut ru);
        for i in 0..nu_raw {
            ru[i] -= mz[i] + ku[i];
        }
        // r_p = −Δt s f_p − Qᵀ uₙ − S pₙ + Qᵀ ū + (S + Δt H) p̄.
        let mut rp: Vec<f64> = f_p.iter().map(|f| -dt * load * f).collect();
        let w: Vec<f64> = ubar.iter().zip(&un).map(|(b, n)| b - n).collect();
        mul_t_add(sys.coupling(), &w, &mut rp);
        let dp: Vec<f64> = pbar.iter().zip(&prev.p).map(|(b, n)| b - n).collect();
        let mut sp = vec![0.0; np_raw];
        sys.storage().mul_vec(&dp, &mut sp);
        let mut hp = vec![0.0; np_raw];
        sys.flow().mul_vec(&pbar, &mut hp);
        for k in 0..np_raw {
            rp[k] += sp[k] + dt * hp[k];
        }
        let mut x = sys.gather(&ru, &rp);
        self.factor.solve_in_place(&mut x);
        let next = sys.scatter(&x, &ubar, &pbar)?;
        let u = next.u_flat();
        let (mut v, mut a) = (vec![0.0; nu_raw], vec![0.0; nu_raw]);
        g.correct(&u, &v_hat, &a_hat, &mut v, &mut a);
        Ok(DynState {
            u: next.u,
            v: pairs(&v),
            a: pairs(&a),
            p: next.p,
        })
    }

    /// Kinetic energy ½ u̇ᵀ M u̇ of a state.
    pub fn kinetic_energy(&self, s: &DynState) -> f64 {
        let v = flat(&s.v);
        let mut mv = vec![0.0; v.len()];
        self.sys.mass().mul_vec(&v, &mut mv);
        0.5 * dot(&v, &mv)
    }

    /// The undrained system's conserved energy at load `load`:
    /// ½u̇ᵀMu̇ + ½uᵀKu + ½pᵀSp − s f_uᵀu (module docs).
    pub fn energy(&self, s: &DynState, load: f64) -> f64 {
        let f_u = self.sys.forces();
        let u = flat(&s.u);
        self.kinetic_energy(s) + self.sys.energy(&s.poro()) - load * dot(f_u, &u)
    }

    /// Fluid content per corner node, Qᵀu + S p.
    pub fn fluid_content(&self, s: &DynState) -> Vec<f64> {
        let sys = self.sys;
        let mut c = vec![0.0; s.p.len()];
        mul_t_add(sys.coupling(), &flat(&s.u), &mut c);
        let mut sp = vec![0.0; s.p.len()];
        sys.storage().mul_vec(&s.p, &mut sp);
        for (c, s) in c.iter_mut().zip(&sp) {
            *c += s;
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, generate};
    use crate::solvers::crack_path::poro::tests::{roller, uniform_sizing};
    use crate::solvers::crack_path::poro::{
        Boundary, PoroMaterial, PressureCondition, SideCondition,
    };

    /// A column W × H: rollers on the sides, fixed bottom, a compressive
    /// step traction σ₀ on the top, impervious everywhere.
    fn column(width: f64, height: f64, h: f64) -> TriMesh {
        let domain = CrackedDomain {
            width,
            height,
            crack: Vec::new(),
        };
        generate(&domain, &uniform_sizing(h)).unwrap()
    }

    fn column_boundary(load: f64) -> Boundary {
        Boundary {
            bottom: SideCondition {
                displacement: [Some(0.0), Some(0.0)],
                ..SideCondition::FREE
            },
            right: roller(0),
            left: roller(0),
            top: SideCondition {
                traction: [0.0, -load],
                pressure: PressureCondition::Inflow(0.0),
                ..SideCondition::FREE
            },
        }
    }

    /// Sandstone-like, undrained (k/μ = 0), compressible constituents.
    fn rock(biot_modulus: f64, alpha: f64) -> PoroMaterial {
        PoroMaterial {
            shear: 6.0e9,
            nu: 0.2,
            biot_coefficient: alpha,
            biot_modulus,
            mobility: 0.0,
            density: 2400.0,
        }
    }

    /// The undrained P-wave speed of uniaxial strain, √((λ + 2G + α²M)/ρ).
    fn undrained_speed(m: &PoroMaterial) -> f64 {
        ((m.constrained_modulus() + m.biot_coefficient.powi(2) * m.biot_modulus) / m.density).sqrt()
    }

    /// Mean u_y over the nodes within h/4 of height y.
    fn mean_uy(mesh: &TriMesh, s: &DynState, y: f64, tol: f64) -> f64 {
        let (mut sum, mut n) = (0.0, 0);
        for (i, x) in mesh.nodes.iter().enumerate() {
            if (x[1] - y).abs() < tol {
                sum += s.u[i][1];
                n += 1;
            }
        }
        assert!(n > 0);
        sum / n as f64
    }

    /// Front speed and particle velocity of the step wave in the column:
    /// u_y at mid-height is −v (t − t_a) between the front's arrival
    /// t_a = (H/2)/c and the return of its reflection from the fixed bottom
    /// at 1.5 H/c, v = σ₀/(ρc); a least-squares line over [0.8, 1.3] H/c
    /// gives both. Returns (c_measured/c, v_measured/v).
    fn wave(material: PoroMaterial, h: f64, steps_per_transit: f64) -> (f64, f64) {
        let (width, height, load) = (0.1, 2.0, 1.0e6);
        let mesh = column(width, height, h);
        let sys = PoroSystem::new(&mesh, material, &column_boundary(load)).unwrap();
        let c = undrained_speed(&material);
        let transit = height / c;
        let dt = transit / steps_per_transit;
        let dynamics = PoroDynamics::new(&sys, Gn22::new(0.6, 0.605, dt).unwrap()).unwrap();
        let mut s = DynState::at_rest(&mesh);
        let (mut ts, mut us) = (Vec::new(), Vec::new());
        let mut t = 0.0;
        while t < 1.3 * transit {
            s = dynamics.step(&s, 1.0).unwrap();
            t += dt;
            if t >= 0.8 * transit {
                ts.push(t);
                us.push(mean_uy(&mesh, &s, 0.5 * height, 0.25 * h));
            }
        }
        let n = ts.len() as f64;
        let (mt, mu) = (ts.iter().sum::<f64>() / n, us.iter().sum::<f64>() / n);
        let sxy: f64 = ts.iter().zip(&us).map(|(t, u)| (t - mt) * (u - mu)).sum();
        let sxx: f64 = ts.iter().map(|t| (t - mt).powi(2)).sum();
        let slope = sxy / sxx;
        let t_a = mt - mu / slope;
        let v = load / (material.density * c);
        ((0.5 * height / t_a) / c, -slope / v)
    }

    /// The undrained front travels at √((λ + 2G + α²M)/ρ) with the particle
    /// velocity σ₀/(ρc) of its impedance, on two parameter sets (a stiff
    /// and a soft fluid: α²M = 1.25 and 0.2 times λ + 2G; measured −1.0 % and
    /// 0.0 % at h = H/80, Δt = (H/c)/80). Tolerance 3 %:
    /// the β₁ = 0.6 damping and the mesh's dispersion smear the front over
    /// a few elements, which the fitted line over 0.5 H/c averages; the
    /// refinement test shows the error falling.
    #[test]
    fn undrained_wave_speed_and_impedance() {
        for m in [rock(2.0e10, 1.0), rock(5.0e9, 0.8)] {
            let (c, v) = wave(m, 0.025, 80.0);
            eprintln!(
                "α²M/(λ+2G) = {:.2}: c/c_u = {c:.5}, v/v_u = {v:.5}",
                m.biot_coefficient.powi(2) * m.biot_modulus / m.constrained_modulus()
            );
            assert!((c - 1.0).abs() < 0.03, "speed ratio {c} for {m:?}");
            assert!((v - 1.0).abs() < 0.03, "velocity ratio {v} for {m:?}");
        }
    }

    /// Halving h and Δt together brings the measured speed and particle
    /// velocity closer to the closed form (speed −2.2 % at h = H/40, Δt =
    /// (H/c)/40; −1.0 % at half both: first order, the β₁ = 0.6 damping).
    #[test]
    fn undrained_wave_converges_under_refinement() {
        let m = rock(2.0e10, 1.0);
        let coarse = wave(m, 0.05, 40.0);
        let fine = wave(m, 0.025, 80.0);
        let err = |(c, v): (f64, f64)| (c - 1.0).abs().max((v - 1.0).abs());
        eprintln!("coarse {coarse:?} fine {fine:?}");
        assert!(err(fine) < err(coarse), "coarse {coarse:?}, fine {fine:?}");
    }

    /// No flow (H = 0), impervious: each node's fluid content Qᵀu + Sp
    /// stays at its initial value to round-off for β₁ = ½ and 0.6; with
    /// β₁ = β₂ = ½ the energy ½u̇ᵀMu̇ + ½uᵀKu + ½pᵀSp − f_uᵀu stays at its
    /// value after the first step (the load steps on there, from rest) to
    /// round-off over 200 steps; with β₁ = 0.6 it falls (numerical damping).
    #[test]
    fn no_flow_conserves_fluid_content_and_the_trapezoidal_rule_energy() {
        let material = rock(2.0e10, 1.0);
        let load = 1.0e6;
        let mesh = column(0.1, 1.0, 0.05);
        let sys = PoroSystem::new(&mesh, material, &column_boundary(load)).unwrap();
        let dt = 1.0 / undrained_speed(&material) / 40.0;
        for (b1, b2, conserves) in [(0.5, 0.5, true), (0.6, 0.605, false)] {
            let dynamics = PoroDynamics::new(&sys, Gn22::new(b1, b2, dt).unwrap()).unwrap();
            let mut s = dynamics.step(&DynState::at_rest(&mesh), 1.0).unwrap();
            let e1 = dynamics.energy(&s, 1.0);
            let mut scale = dynamics.kinetic_energy(&s);
            let mut e = e1;
            let (mut worst, mut drift) = (0.0f64, 0.0f64);
            for _ in 0..200 {
                s = dynamics.step(&s, 1.0).unwrap();
                e = dynamics.energy(&s, 1.0);
                scale = scale.max(dynamics.kinetic_energy(&s));
                let content = dynamics.fluid_content(&s);
                let mut qu = vec![0.0; s.p.len()];
                mul_t_add(sys.coupling(), &flat(&s.u), &mut qu);
                let qmax = qu.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                let cmax = content.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                worst = worst.max(cmax / qmax);
                assert!(
                    qmax > 0.0 && cmax <= 1e-10 * qmax,
                    "content {cmax} against Qᵀu {qmax}"
                );
                drift = drift.max((e - e1).abs() / scale);
                if conserves {
                    assert!(
                        (e - e1).abs() <= 1e-9 * scale,
                        "energy {e1} → {e}, kinetic up to {scale}"
                    );
                }
            }
            eprintln!(
                "β₁ = {b1}: content/Qᵀu ≤ {worst:.1e}, |ΔE|/kinetic ≤ {drift:.1e}, end {:.3e}",
                (e - e1) / scale
            );
            if !conserves {
                assert!(
                    e < e1 - 1e-3 * scale,
                    "β₁ = 0.6 should dissipate: {e1} → {e} ({scale})"
                );
            }
        }
    }

    /// Without inertia (ρ = 0, so M = 0) the dynamic step is the
    /// quasi-static backward-Euler step of [`PoroSystem::step`]: the same
    /// matrix and right-hand side, so the same consolidation to round-off,
    /// on a drained, consolidating column (Terzaghi's).
    #[test]
    fn without_inertia_the_step_is_the_quasi_static_one() {
        let mut material = rock(2.0e10, 0.9);
        material.mobility = 1.0e-12;
        material.density = 0.0;
        let mut boundary = column_boundary(1.0e6);
        boundary.top.pressure = PressureCondition::Prescribed(0.0);
        let mesh = column(0.25, 1.0, 0.1);
        let mut sys = PoroSystem::new(&mesh, material, &boundary).unwrap();
        let dt = 1.0e-3;
        let mut quasi = PoroState::zeros(&mesh);
        let mut dynamic = DynState::at_rest(&mesh);
        for _ in 0..5 {
            quasi = sys.step(&quasi, dt).unwrap();
        }
        let sys = sys;
        let dynamics = PoroDynamics::new(&sys, Gn22::new(0.6, 0.605, dt).unwrap()).unwrap();
        for _ in 0..5 {
            dynamic = dynamics.step(&dynamic, 1.0).unwrap();
        }
        let pmax = quasi.p.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        let umax = quasi.u.iter().flatten().fold(0.0f64, |m, u| m.max(u.abs()));
        assert!(pmax > 0.1e6, "the column consolidates: p up to {pmax}");
        for (a, b) in quasi.p.iter().zip(&dynamic.p) {
            assert!((a - b).abs() <= 1e-10 * pmax, "{a} against {b}");
        }
        for (a, b) in quasi.u.iter().flatten().zip(dynamic.u.iter().flatten()) {
            assert!((a - b).abs() <= 1e-10 * umax, "{a} against {b}");
        }
    }

    /// Issue 23 verification 5 for the dynamic fields: remeshing the same
    /// column mid-wave with a different mesh and transferring (u, u̇, ü, p,
    /// ṗ) changes the energy by less than 10⁻³ relative.
    #[test]
    fn remesh_mid_wave_keeps_the_energy() {
        let material = rock(2.0e10, 1.0);
        let load = 1.0e6;
        let boundary = column_boundary(load);
        let old = column(0.1, 1.0, 0.02);
        let sys = PoroSystem::new(&old, material, &boundary).unwrap();
        let transit = 1.0 / undrained_speed(&material);
        let g = Gn22::new(0.6, 0.605, transit / 100.0).unwrap();
        let dynamics = PoroDynamics::new(&sys, g).unwrap();
        let mut s = DynState::at_rest(&old);
        for _ in 0..50 {
            s = dynamics.step(&s, 1.0).unwrap();
        }
        let new = column(0.1, 1.0, 0.017);
        assert_ne!(new.nodes.len(), old.nodes.len());
        let moved = s.transfer(&Transfer::new(&old, &new).unwrap()).unwrap();
        let sys2 = PoroSystem::new(&new, material, &boundary).unwrap();
        let dynamics2 = PoroDynamics::new(&sys2, g).unwrap();
        let (k0, k1) = (
            dynamics.kinetic_energy(&s),
            dynamics2.kinetic_energy(&moved),
        );
        let (f0, f1) = (sys.energy(&s.poro()), sys2.energy(&moved.poro()));
        let (e0, e1) = (k0 + f0, k1 + f1);
        eprintln!("kinetic {k0:.6e} → {k1:.6e}, free {f0:.6e} → {f1:.6e}");
        assert!(((e1 - e0) / e0).abs() < 1e-3, "{e0} → {e1}");
        // And the run goes on from the transferred state.
        let next = dynamics2.step(&moved, 1.0).unwrap();
        assert!(next.u.iter().flatten().all(|x| x.is_finite()));
    }
}
