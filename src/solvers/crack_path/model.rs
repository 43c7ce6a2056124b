//! A dry, quasi-static crack-path model as a kernel handler: the paper's
//! advance rule (§4) driven by the kernel's cascade (PHYSICS.md §1).
//!
//! * Rupturable element k is tip k of the initial crack (the polyline's
//!   start end first when it lies inside; an edge notch, whose start is its
//!   mouth on the boundary, has one tip, its end); its threshold is f_t,
//!   kept after every advance ([`Handler::redraw_threshold`] gives f_t and
//!   draws nothing).
//! * `equilibrate` rebuilds the mesh from the current polyline when it
//!   changed (a global remesh, [`generate_subdivided`]: each segment keeps
//!   the subdivision [`subdivide_segment`] gave it when it was made, so the
//!   crack edges of the existing crack are the same on every mesh), solves the elastic problem at
//!   unit load and evaluates the tip rule ([`tip::evaluate`]) at every tip.
//!   The problem is linear and the rule homogeneous of degree one in the
//!   stress, so σ₁ at load L is L times its unit-load value and the
//!   direction does not depend on L: [`Handler::load_to_next_threshold`]
//!   is exact (the quasi-static extremal drive).
//! * `exceedances`: the tips with σ₁(θ*) > f_t (Rankine).
//! * `rupture(k)`: tip k advances by Δs normal to σ₁ (the rule's advance
//!   direction); the new segment joins the polyline; the next `equilibrate`
//!   remeshes and re-solves at the same load, so the cascade goes on while
//!   the criterion holds (any number of advances per drive tick).
//! * The run ends ([`Handler::is_collapsed`]) when a tip would come closer
//!   than 2 r_c to the boundary (the ring would leave the domain; that
//!   advance is not made) or after `max_advances` advances in all; the
//!   other ruptures of the same cascade iteration still apply, then no tip
//!   exceeds any more.
//!
//! Output ([`crate::output::ModelOutput`], `output.rs` of this folder): the
//! path table `crack_path.csv` ([`PATH_COLUMNS`], one row per advance) and,
//! with `fields = "every-remesh"`, a field station after every remesh of a
//! tick (the model keeps the snapshots of the current tick only).

use super::elastic::{Elastic, Loading, Material};
use super::tip::{self, TipRule, TipStress};
use crate::kernel::digest::Fnv64;
use crate::kernel::{
    ElementFault, ElementId, EquilibriumError, ErrorSource, Exceedance, Handler, HandlerError,
    RuptureOutcome, Trigger,
};
use crate::numerics::tri::mesh::{
    CrackedDomain, MeshSizing, TriMesh, generate_subdivided, subdivide_segment,
};
use crate::output::fields::FieldSnapshot;
use rand_pcg::Pcg64;

/// What the model is built from.
#[derive(Debug, Clone, PartialEq)]
pub struct CrackPathSetup {
    /// The rectangle and the initial crack polyline (an end inside the
    /// domain is a tip, an end on its boundary a mouth).
    pub domain: CrackedDomain,
    /// The far-field stress (σ_xx, σ_yy, σ_xy) per unit drive load.
    pub far_field_per_load: [f64; 3],
    /// The skeleton's elastic constants.
    pub material: Material,
    /// Mesh sizes (rebuilt after every advance).
    pub sizing: MeshSizing,
    /// The tip rule (ring radius, samples, f_t).
    pub rule: TipRule,
    /// The advance length Δs.
    pub delta_s: f64,
    /// The run ends after this many advances in all.
    pub max_advances: u32,
}

/// One advance of the path: which tip, where it went, at what load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// The tip (element id).
    pub tip: usize,
    /// The new tip position.
    pub point: [f64; 2],
    /// The drive load at the advance.
    pub load: f64,
    /// The kink of the new segment from the previous one (radians).
    pub kink: f64,
    /// The drive tick (step) of the advance, from 1.
    pub step: u64,
    /// The simulation time of that tick.
    pub time: f64,
}

/// Columns of `crack_path.csv`, one row per advance: its number (from 1),
/// the drive tick and time, the load, the tip, the new tip position and
/// the kink from the previous segment in degrees.
pub const PATH_COLUMNS: [&str; 8] = [
    "advance", "step", "time", "load", "tip", "x", "y", "kink_deg",
];

/// The mesh and the unit-load solution on it.
#[derive(Debug, Clone)]
pub(super) struct Solved {
    /// The mesh of the current polyline.
    pub(super) mesh: TriMesh,
    /// Nodal displacement at unit load.
    pub(super) u: Vec<[f64; 2]>,
    /// Recovered nodal stress (σ_xx, σ_yy, σ_xy) at unit load.
    pub(super) stress: Vec<[f64; 3]>,
}

/// The crack-path handler.
#[derive(Debug, Clone)]
pub struct CrackPath {
    pub(super) setup: CrackPathSetup,
    pub(super) crack: Vec<[f64; 2]>,
    /// The fixed subdivision of each crack segment (its interior stations,
    /// from the segment's start), made when the segment is made.
    pub(super) stations: Vec<Vec<[f64; 2]>>,
    /// For each tip (element id), true when it is the polyline's start.
    at_start: Vec<bool>,
    pub(super) load: f64,
    time: f64,
    step: u64,
    /// The tip rule at unit load, for each tip; empty until solved.
    unit: Vec<TipStress>,
    /// The polyline `solved` was computed for.
    solved_for: Option<Vec<[f64; 2]>>,
    pub(super) solved: Option<Solved>,
    advances: Vec<u32>,
    path: Vec<Advance>,
    collapsed: bool,
    /// Keep a field snapshot after every remesh of the current tick.
    pub(super) keep_tick_snapshots: bool,
    /// The snapshots (fields, crack) of the current tick, oldest first.
    pub(super) tick_snapshots: Vec<(FieldSnapshot, FieldSnapshot)>,
    /// A remesh whose state no snapshot holds yet (the extremal drive's
    /// first solve comes before the tick's drive is applied).
    unseen_remesh: bool,
}

const MODEL: &str = "crack_path";

impl CrackPath {
    /// The model before its first solve.
    pub fn new(setup: CrackPathSetup) -> Self {
        let crack = setup.domain.crack.clone();
        let stations = crack
            .windows(2)
            .map(|s| subdivide_segment(s[0], s[1], &setup.sizing))
            .collect();
        let at_start = setup
            .domain
            .tip_vertices()
            .into_iter()
            .map(|i| i == 0)
            .collect::<Vec<_>>();
        CrackPath {
            advances: vec![0; at_start.len()],
            at_start,
            setup,
            crack,
            stations,
            load: 0.0,
            time: 0.0,
            step: 0,
            unit: Vec::new(),
            solved_for: None,
            solved: None,
            path: Vec::new(),
            collapsed: false,
            keep_tick_snapshots: false,
            tick_snapshots: Vec::new(),
            unseen_remesh: false,
        }
    }

    /// Keep a field snapshot after every remesh of a tick (`fields = "every-remesh"`).
    pub fn with_tick_snapshots(mut self, keep: bool) -> Self {
        self.keep_tick_snapshots = keep;
        self
    }

    /// The current crack polyline.
    pub fn crack(&self) -> &[[f64; 2]] {
        &self.crack
    }

    /// Every advance so far, in order.
    pub fn path(&self) -> &[Advance] {
        &self.path
    }

    /// The number of tips (rupturable elements).
    pub fn tip_count(&self) -> usize {
        self.at_start.len()
    }

    /// The path as the rows of `crack_path.csv` ([`PATH_COLUMNS`]).
    pub fn path_rows(&self) -> Vec<Vec<f64>> {
        self.path
            .iter()
            .enumerate()
            .map(|(i, a)| {
                vec![
                    (i + 1) as f64,
                    a.step as f64,
                    a.time,
                    a.load,
                    a.tip as f64,
                    a.point[0],
                    a.point[1],
                    a.kink.to_degrees(),
                ]
            })
            .collect()
    }

    /// The position of tip `k`.
    pub(super) fn tip_point(&self, k: usize) -> [f64; 2] {
        if self.at_start[k] {
            self.crack[0]
        } else {
            self.crack[self.crack.len() - 1]
        }
    }

    /// Remesh and solve at unit load when the polyline changed; true when it did.
    fn solve_unit(&mut self) -> Result<bool, HandlerError> {
        if self.solved_for.as_deref() == Some(&self.crack[..]) {
            return Ok(false);
        }
        let fail = |hint: &'static str, e: ErrorSource| {
            HandlerError::Equilibrium(EquilibriumError::Solve {
                model: MODEL,
                time: self.time,
                source: e,
                hint,
            })
        };
        let domain = CrackedDomain {
            crack: self.crack.clone(),
            ..self.setup.domain.clone()
        };
        let mesh = generate_subdivided(&domain, &self.stations, &self.setup.sizing)
            .map_err(|e| fail("the crack path could not be meshed", ErrorSource::new(e)))?;
        let loading = Loading {
            far_field: self.setup.far_field_per_load,
            crack_pressure: 0.0,
        };
        let sol = Elastic::solve(&mesh, self.setup.material, &loading)
            .map_err(|e| fail("the elastic problem is singular", ErrorSource::new(e)))?;
        self.unit = mesh
            .tips
            .iter()
            .map(|t| tip::evaluate(&sol, t, &self.setup.rule))
            .collect::<Result<_, _>>()
            .map_err(|e| fail("refine h_tip against the ring radius", ErrorSource::new(e)))?;
        let (u, stress) = (sol.u.clone(), sol.recovered_stress());
        drop(sol);
        self.solved = Some(Solved { mesh, u, stress });
        self.solved_for = Some(self.crack.clone());
        Ok(true)
    }

    /// σ₁(θ*) of tip k at the current load.
    fn sigma1(&self, k: usize) -> f64 {
        self.load * self.unit[k].sigma1
    }

    fn tip_state(&self, k: usize) -> Option<(f64, f64)> {
        (!self.collapsed && k < self.unit.len())
            .then(|| (self.sigma1(k), self.setup.rule.tensile_strength))
    }
}

impl Handler for CrackPath {
    fn model(&self) -> &'static str {
        MODEL
    }

    fn element_count(&self) -> usize {
        self.at_start.len()
    }

    fn apply_drive(&mut self, time: f64, load: f64) -> Result<(), HandlerError> {
        if !load.is_finite() {
            return Err(crate::kernel::DriveError::NonFiniteLoad(load).into());
        }
        self.time = time;
        self.load = load;
        self.step += 1;
        self.tick_snapshots.clear();
        Ok(())
    }

    fn load_to_next_threshold(&mut self) -> Result<Option<Trigger>, HandlerError> {
        if self.solve_unit()? {
            self.unseen_remesh = true;
        }
        if self.collapsed {
            return Ok(None);
        }
        let f_t = self.setup.rule.tensile_strength;
        Ok((0..self.unit.len())
            .filter(|&k| self.unit[k].sigma1 > 0.0)
            .map(|k| (k, f_t / self.unit[k].sigma1))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .map(|(k, load)| Trigger {
                load,
                element: k as ElementId,
            }))
    }

    fn equilibrate(&mut self) -> Result<(), HandlerError> {
        if self.solve_unit()? {
            self.unseen_remesh = true;
        }
        if self.keep_tick_snapshots && std::mem::take(&mut self.unseen_remesh) {
            let snapshots = (self.snapshot(), self.crack_snapshot());
            self.tick_snapshots.push(snapshots);
        }
        Ok(())
    }

    fn exceedances(&self, out: &mut Vec<Exceedance>) {
        crate::kernel::scan_exceedances(self.unit.len(), out, |k| self.tip_state(k));
    }

    fn exceedance_of(&self, element: ElementId) -> Option<Exceedance> {
        crate::kernel::exceedance_from(element, self.unit.len(), |k| self.tip_state(k))
    }

    fn redraw_threshold(&self, _element: ElementId, _rng: &mut Pcg64) -> Option<f64> {
        Some(self.setup.rule.tensile_strength)
    }

    fn rupture(
        &mut self,
        element: ElementId,
        new_threshold: Option<f64>,
    ) -> Result<RuptureOutcome, HandlerError> {
        let fault = |what| HandlerError::Element { element, what };
        let k = usize::try_from(element)
            .ok()
            .filter(|&k| k < self.unit.len())
            .ok_or(fault(ElementFault::NoSuch {
                element: "tip",
                model: MODEL,
                count: self.unit.len(),
            }))?;
        let f_t = self.setup.rule.tensile_strength;
        if new_threshold != Some(f_t) {
            return Err(fault(ElementFault::NewThreshold {
                law: format!("a tip keeps its threshold f_t = {f_t}"),
                given: new_threshold,
            }));
        }
        let p = self.tip_point(k);
        let d = self.unit[k].advance;
        let q = [
            p[0] + self.setup.delta_s * d[0],
            p[1] + self.setup.delta_s * d[1],
        ];
        let margin = 2.0 * self.setup.rule.ring_radius;
        let dom = &self.setup.domain;
        let inside = q[0] > margin
            && q[1] > margin
            && q[0] < dom.width - margin
            && q[1] < dom.height - margin;
        self.advances[k] += 1;
        if !inside {
            self.collapsed = true;
        } else {
            let sizing = &self.setup.sizing;
            if self.at_start[k] {
                self.stations.insert(0, subdivide_segment(q, p, sizing));
                self.crack.insert(0, q);
            } else {
                self.stations.push(subdivide_segment(p, q, sizing));
                self.crack.push(q);
            }
            self.path.push(Advance {
                tip: k,
                point: q,
                load: self.load,
                kink: self.unit[k].kink,
                step: self.step,
                time: self.time,
            });
            if self.path.len() >= self.setup.max_advances as usize {
                self.collapsed = true;
            }
        }
        Ok(RuptureOutcome {
            damage_after: self.advances[k],
            stiffness_after: if self.collapsed { 0.0 } else { 1.0 },
        })
    }

    fn is_collapsed(&self) -> bool {
        self.collapsed
    }

    fn observable_names(&self) -> Vec<String> {
        let mut names = vec!["crack_length".to_string(), "advances".to_string()];
        for k in 0..self.tip_count() {
            names.push(format!("tip{k}_x"));
            names.push(format!("tip{k}_y"));
        }
        names
    }

    fn observables(&self) -> Vec<f64> {
        let length: f64 = self
            .crack
            .windows(2)
            .map(|s| ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt())
            .sum();
        let mut out = vec![length, self.path.len() as f64];
        for k in 0..self.tip_count() {
            let p = self.tip_point(k);
            out.extend([p[0], p[1]]);
        }
        out
    }

    fn state_digest(&self) -> u64 {
        let mut d = Fnv64::new();
        d.u64(self.crack.len() as u64).f64(self.load);
        for p in &self.crack {
            d.f64(p[0]).f64(p[1]);
        }
        d.bytes(&[u8::from(self.collapsed)]);
        d.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::rng::{Stream, stream};
    use crate::kernel::{CascadeConfig, DriveMode, Kernel, TickRecord};

    /// A crack of half-length 1 at 45° to σ_yy in an 8 × 8 plate, Δs = 0.2.
    pub(super) fn setup() -> CrackPathSetup {
        let d = [std::f64::consts::FRAC_1_SQRT_2; 2];
        let ring_radius = 0.05;
        CrackPathSetup {
            domain: CrackedDomain {
                width: 8.0,
                height: 8.0,
                crack: vec![
                    [4.0 - d[0], 4.0 - d[1]],
                    [4.0, 4.0],
                    [4.0 + d[0], 4.0 + d[1]],
                ],
            },
            far_field_per_load: [0.0, 1.0, 0.0],
            material: Material {
                shear: 0.4,
                nu: 0.25,
            },
            sizing: MeshSizing {
                h_tip: ring_radius / 8.0,
                h_crack: 0.05,
                h_far: 0.8,
                grading: 0.15,
                min_angle_deg: 25.0,
            },
            rule: TipRule {
                ring_radius,
                samples: 360,
                tensile_strength: 1.0,
            },
            delta_s: 0.2,
            max_advances: 6,
        }
    }

    fn run() -> (Vec<TickRecord>, CrackPath) {
        let mut model = CrackPath::new(setup());
        let mut kernel = Kernel::new(
            CascadeConfig::default(),
            DriveMode::QuasistaticExtremal {
                dt: 1.0,
                max_ticks: Some(3),
            },
        );
        let mut rng = stream(1, Stream::Rupture);
        let mut ticks = Vec::new();
        kernel.run(&mut model, &mut rng, &mut ticks).unwrap();
        (ticks, model)
    }

    /// The cascade: the extremal drive brings the tips to f_t, the crack
    /// then runs at that load (load control: K grows with the length), both
    /// tips advancing in each iteration, the first segment kinked near
    /// Erdogan & Sih's −53.1° and the next ones turning towards the
    /// direction normal to the load; the path is point-symmetric about the
    /// centre, and two runs give identical ticks.
    #[test]
    fn inclined_crack_kinks_and_turns_normal_to_the_load() {
        let (ticks, model) = run();
        let (again, _) = run();
        assert_eq!(ticks, again, "deterministic");
        assert_eq!(ticks.len(), 1, "one drive tick, then the run ends");
        let t = &ticks[0];
        assert!(t.events.len() >= 6, "{} advances", t.events.len());
        assert_eq!(t.events.len(), model.path().len());
        assert!(t.iterations >= 3, "both tips advance in most iterations");
        assert!(model.is_collapsed());
        let path = model.path();
        let first = path.iter().find(|a| a.tip == 1).unwrap();
        let es = tip::erdogan_sih(1.0).to_degrees();
        assert!(
            (first.kink.to_degrees() - es).abs() < 3.0,
            "{} vs {es}",
            first.kink.to_degrees()
        );
        // Absolute direction of each end segment from the x axis: the first
        // at 45° − 53° ≈ −8°, the later ones closer to 0° (normal to σ_yy).
        let c = model.crack();
        let n = c.len();
        let angle = |p: [f64; 2], q: [f64; 2]| (q[1] - p[1]).atan2(q[0] - p[0]).to_degrees();
        let first_abs = angle(c[n - 4], c[n - 3]);
        let last_abs = angle(c[n - 2], c[n - 1]);
        assert!(
            last_abs.abs() < first_abs.abs(),
            "turns: {first_abs} then {last_abs}"
        );
        // Point symmetry: the k-th advance of tip 0 mirrors that of tip 1 through (4, 4).
        let of = |tip: usize| path.iter().filter(move |a| a.tip == tip).map(|a| a.point);
        for (a, b) in of(0).zip(of(1)) {
            assert!(
                (a[0] + b[0] - 8.0).abs() < 0.02 && (a[1] + b[1] - 8.0).abs() < 0.02,
                "{a:?} {b:?}"
            );
        }
        assert!(of(0).count() >= 2 && of(1).count() >= 2);
    }
    /// The crack's subdivision is fixed when a segment is made: after an
    /// advance of each tip (one at the polyline's start, one at its end) and
    /// the remesh, every crack edge of the old mesh is a crack edge of the
    /// new one with bit-identical end positions, on both faces (the plus and
    /// minus copies are distinct nodes there, apart from the old tips), and
    /// the old segment's edge keeps its segment (shifted by one when a
    /// segment was prepended).
    #[test]
    fn old_crack_stations_survive_a_remesh() {
        let mut model = CrackPath::new(setup());
        model.apply_drive(1.0, 1.0).unwrap();
        model.equilibrate().unwrap();
        let edges = |m: &CrackPath| -> Vec<(usize, [u64; 4], bool)> {
            let mesh = &m.solved.as_ref().unwrap().mesh;
            mesh.crack_edges
                .iter()
                .map(|e| {
                    let (a, b) = (mesh.nodes[e.plus[0]], mesh.nodes[e.plus[2]]);
                    assert_eq!(mesh.nodes[e.minus[0]], a);
                    assert_eq!(mesh.nodes[e.minus[2]], b);
                    let split = e.plus[1] != e.minus[1];
                    (e.segment, [a[0], a[1], b[0], b[1]].map(f64::to_bits), split)
                })
                .collect()
        };
        let before = edges(&model);
        let f_t = model.setup.rule.tensile_strength;
        model.rupture(0, Some(f_t)).unwrap();
        model.rupture(1, Some(f_t)).unwrap();
        model.equilibrate().unwrap();
        let after = edges(&model);
        assert_eq!(model.crack().len(), 5);
        assert!(after.len() > before.len());
        for (seg, ends, split) in &before {
            assert!(split);
            assert!(
                after.contains(&(seg + 1, *ends, true)),
                "old crack edge {ends:?} of segment {seg} is gone"
            );
        }
        // Old tips are now interior crack vertices: two copies each.
        let mesh = &model.solved.as_ref().unwrap().mesh;
        for old_tip in [model.setup.domain.crack[0], model.setup.domain.crack[2]] {
            let copies = (0..mesh.corner_count)
                .filter(|&n| mesh.nodes[n] == old_tip)
                .count();
            assert_eq!(copies, 2, "old tip {old_tip:?}");
        }
    }
}

/// The path table of docs/validation-crack-path.md: the 45° crack of
/// `tests::setup` run until a tip nears the boundary (`--ignored --nocapture`).
#[cfg(test)]
#[test]
#[ignore = "prints the path table of docs/validation-crack-path.md (about 40 remeshes)"]
fn path_table() {
    use crate::kernel::rng::{Stream, stream};
    use crate::kernel::{CascadeConfig, DriveMode, Kernel};
    let mut setup = tests::setup();
    setup.max_advances = 200;
    let mut model = CrackPath::new(setup);
    let mut kernel = Kernel::new(
        CascadeConfig::default(),
        DriveMode::QuasistaticExtremal {
            dt: 1.0,
            max_ticks: Some(3),
        },
    );
    let mut ticks = Vec::new();
    kernel
        .run(&mut model, &mut stream(1, Stream::Rupture), &mut ticks)
        .unwrap();
    println!("| advance | tip | x | y | kink from the previous segment | load |");
    println!("|---|---|---|---|---|---|");
    for (i, a) in model.path().iter().enumerate() {
        println!(
            "| {} | {} | {:.3} | {:.3} | {:+.1}° | {:.4} |",
            i + 1,
            a.tip,
            a.point[0],
            a.point[1],
            a.kink.to_degrees(),
            a.load
        );
    }
}
