//! The crack-path model's output: what a run directory gets from it.
//!
//! * `crack_path.csv` ([`super::model::PATH_COLUMNS`]): one row per advance.
//! * Saturated model: `tip.csv` ([`super::model::TIP_COLUMNS`]), one row
//!   per advance (time, tip position, kink angle, mouth and tip pressure);
//!   the stations' stress arrays are the effective stress σ′ = σ + α p m
//!   (the one the tip rule reads), with the pore pressure `p_Pa` (P1 on the
//!   corner nodes, a mid-side node the mean of its edge's corners), and a
//!   second map per station, `maps/p_NNN.png`: p from its minimum to its
//!   maximum with the crack path drawn over it.
//! * [`CrackPath::snapshot`]: the current mesh as quadratic triangles
//!   (`VTK_QUADRATIC_TRIANGLE` = 22, the element's own node order: three
//!   corners counter-clockwise, then the mid-sides of edges 0–1, 1–2, 2–0;
//!   both copies of a crack-face node are points), with point data `u_m`
//!   (displacement), `sigma1_Pa` (the largest principal stress of the
//!   recovered nodal stress) and `sigma_xx_Pa`, `sigma_yy_Pa`, `sigma_xy_Pa`,
//!   all at the current load (the unit-load fields times the load: the
//!   problem is linear).
//! * [`CrackPath::crack_snapshot`]: the crack as a separate block, its mesh
//!   edges as quadratic edges (`VTK_QUADRATIC_EDGE` = 21: the ends, then the
//!   mid-side node) on the plus face, point data `opening_m` (u⁺ − u⁻ along
//!   the polyline's left normal), cell data `segment` (the polyline segment:
//!   0 … for the notch, then one per advance); saturated and hydraulic
//!   models also `p_Pa`, the pore (for the hydraulic crack: the crack's
//!   fluid) pressure on the plus face (P1: a mid-side node the mean of its
//!   edge's ends).
//! * Hydraulic model: `tip.csv` has [`super::model::TIP_HYDRAULIC_COLUMNS`]
//!   after [`super::model::TIP_COLUMNS`]: the CMOD and the cohesive crack
//!   length at the solve that triggered the advance (the mouth pressure is
//!   `mouth_pressure`).
//! * With `fields = "every-remesh"` the stations are the states after every
//!   remesh ([`crate::output::ModelOutput::tick_stations`]); the `.pvd`
//!   timestep of a station is the number of advances made before it (all
//!   advances of a tick share the tick's time). With `fields = "end"` the run
//!   writes the end state only.
//! * Each station's map `maps/sigma1_NNN.png`: σ₁ on the mesh, the crack
//!   drawn over it in white; the colour scale runs from −f_t to f_t (σ₁ is
//!   singular at a tip, so the scale is saturated there by design).

use super::model::{CrackPath, PATH_COLUMNS, Solved, TIP_COLUMNS, TIP_HYDRAULIC_COLUMNS};
use crate::output::fields::FieldSnapshot;
use crate::output::{FieldMap, ModelOutput, SeriesTable};
use crate::solvers::cohesive::continuum::principal;

impl CrackPath {
    /// The square around the crack, in the domain, whose maps show it when
    /// it is small against the domain: centred on the polyline's bounding
    /// box, of side 1.5 × the larger of its larger side and 8 r_c; `None`
    /// when that square would cover a quarter of the domain or more (the
    /// whole-domain maps show the crack then).
    pub fn crack_window(&self) -> Option<[[f64; 2]; 2]> {
        let crack = self.crack();
        let first = crack.first()?;
        let (mut lo, mut hi) = (*first, *first);
        for p in crack {
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let half = 0.75 * extent.max(8.0 * self.setup.rule.ring_radius);
        let (w, h) = (self.setup.domain.width, self.setup.domain.height);
        if (2.0 * half).powi(2) >= 0.25 * w * h {
            return None;
        }
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let a = [(centre[0] - half).max(0.0), (centre[1] - half).max(0.0)];
        let b = [(centre[0] + half).min(w), (centre[1] + half).min(h)];
        Some([a, b])
    }

    /// The current mesh and its fields, for the snapshots; `None` with no
    /// solution yet, or when the last solve on a new mesh failed (its fields
    /// are empty).
    fn solved_with_fields(&self) -> Option<&Solved> {
        self.solved
            .as_ref()
            .filter(|s| s.u.len() == s.mesh.nodes.len())
    }

    /// The current mesh with u and the stresses at the current load.
    pub fn snapshot(&self) -> FieldSnapshot {
        let time = self.path().len() as f64;
        let Some(sol) = self.solved_with_fields() else {
            return FieldSnapshot {
                time,
                ..FieldSnapshot::default()
            };
        };
        let l = self.field_scale();
        let stress: Vec<[f64; 3]> = sol.stress.iter().map(|s| s.map(|v| l * v)).collect();
        let component = |k: usize| stress.iter().map(|s| s[k]).collect::<Vec<f64>>();
        let mut point_scalars = vec![
            (
                "sigma1_Pa".into(),
                stress.iter().map(|s| principal(*s).0).collect(),
            ),
            ("sigma_xx_Pa".into(), component(0)),
            ("sigma_yy_Pa".into(), component(1)),
            ("sigma_xy_Pa".into(), component(2)),
        ];
        if let Some(p) = &sol.p {
            // P1 on the corners; a mid-side node takes the mean of its edge's corners.
            point_scalars.push(("p_Pa".into(), sol.mesh.corner_field_at_nodes(p)));
        }
        FieldSnapshot {
            time,
            points: sol.mesh.nodes.clone(),
            quadratic_triangles: sol.mesh.elements.clone(),
            point_scalars,
            point_vectors: vec![(
                "u_m".into(),
                sol.u.iter().map(|u| [l * u[0], l * u[1]]).collect(),
            )],
            ..FieldSnapshot::default()
        }
    }

    /// The crack's mesh edges with the opening at the current load.
    pub fn crack_snapshot(&self) -> FieldSnapshot {
        let time = self.path().len() as f64;
        let Some(sol) = self.solved_with_fields() else {
            return FieldSnapshot {
                time,
                ..FieldSnapshot::default()
            };
        };
        let m = &sol.mesh;
        let mut points = Vec::with_capacity(3 * m.crack_edges.len());
        let mut opening = Vec::with_capacity(3 * m.crack_edges.len());
        let mut edges = Vec::with_capacity(m.crack_edges.len());
        let mut segment = Vec::with_capacity(m.crack_edges.len());
        let mut pressure = Vec::with_capacity(3 * m.crack_edges.len());
        for e in &m.crack_edges {
            if let Some(p) = &sol.p {
                let (a, b) = (p[e.plus[0]], p[e.plus[2]]);
                pressure.extend([a, b, 0.5 * (a + b)]);
            }
            let (a, b) = (m.nodes[e.plus[0]], m.nodes[e.plus[2]]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let n = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
            let first = points.len();
            // VTK order: the two ends, then the mid-side node.
            for k in [0, 2, 1] {
                let (p, q) = (sol.u[e.plus[k]], sol.u[e.minus[k]]);
                points.push(m.nodes[e.plus[k]]);
                opening.push(self.field_scale() * ((p[0] - q[0]) * n[0] + (p[1] - q[1]) * n[1]));
            }
            edges.push([first, first + 1, first + 2]);
            segment.push(e.segment as f64);
        }
        let mut point_scalars = vec![("opening_m".into(), opening)];
        if sol.p.is_some() {
            point_scalars.push(("p_Pa".into(), pressure));
        }
        FieldSnapshot {
            time,
            points,
            quadratic_edges: edges,
            point_scalars,
            cell_scalars: vec![("segment".into(), segment)],
            ..FieldSnapshot::default()
        }
    }
}

impl ModelOutput for CrackPath {
    fn series_name(&self) -> Option<&'static str> {
        Some("crack_path")
    }

    fn series_with_tick_and_load(&self) -> bool {
        false
    }

    /// `crack_path.csv`: one row per advance ([`PATH_COLUMNS`]).
    fn series_table(&self) -> Option<SeriesTable> {
        Some(SeriesTable {
            columns: PATH_COLUMNS.map(String::from).to_vec(),
            rows: self.path_rows(),
        })
    }

    /// `tip.csv` of the saturated model ([`TIP_COLUMNS`], one row per advance).
    fn extra_tables(&self) -> Vec<(&'static str, SeriesTable)> {
        if !self.is_saturated() {
            return Vec::new();
        }
        vec![(
            "tip",
            SeriesTable {
                columns: TIP_COLUMNS
                    .iter()
                    .chain(if self.is_hydraulic() {
                        &TIP_HYDRAULIC_COLUMNS[..]
                    } else {
                        &[]
                    })
                    .map(|c| c.to_string())
                    .collect(),
                rows: self.tip_rows().to_vec(),
            },
        )]
    }

    fn field_snapshot(&self) -> Option<FieldSnapshot> {
        Some(self.snapshot())
    }

    fn crack_snapshot(&self) -> Option<FieldSnapshot> {
        Some(CrackPath::crack_snapshot(self))
    }

    fn tick_stations(&self) -> Option<&[(FieldSnapshot, FieldSnapshot)]> {
        self.keep_tick_snapshots
            .then_some(self.tick_snapshots.as_slice())
    }

    /// σ₁ from −f_t to f_t with the crack drawn over it.
    fn field_maps(&self, snapshot: &FieldSnapshot, crack: Option<&FieldSnapshot>) -> Vec<FieldMap> {
        let Some((_, sigma1)) = snapshot
            .point_scalars
            .iter()
            .find(|(n, _)| n == "sigma1_Pa")
        else {
            return Vec::new();
        };
        let overlay: Vec<Vec<[f64; 2]>> = crack
            .map(|c| {
                c.quadratic_edges
                    .iter()
                    .map(|e| vec![c.points[e[0]], c.points[e[2]], c.points[e[1]]])
                    .collect()
            })
            .unwrap_or_default();
        let f_t = self.setup.rule.tensile_strength;
        let effective = if self.is_saturated() {
            " effective"
        } else {
            ""
        };
        let mut maps = vec![FieldMap {
            stem: "sigma1".into(),
            values: sigma1.clone(),
            overlay: overlay.clone(),
            lo: -f_t,
            hi: f_t,
            title: format!(
                "largest principal{effective} stress, {} advances, load {:.4}",
                snapshot.time, self.load
            ),
            label: format!("σ{}₁ (Pa)", if effective.is_empty() { "" } else { "′" }),
            length_unit: "m".into(),
            window: None,
        }];
        if let Some((_, p)) = snapshot.point_scalars.iter().find(|(n, _)| n == "p_Pa") {
            let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let (lo, hi) = if hi > lo {
                (lo, hi)
            } else {
                (lo - 1.0, lo + 1.0)
            };
            maps.push(FieldMap {
                stem: "p".into(),
                values: p.clone(),
                overlay,
                lo,
                hi,
                title: format!(
                    "pore pressure and the crack path, {} advances, t = {} s",
                    snapshot.time,
                    self.time()
                ),
                label: "p (Pa)".into(),
                length_unit: "m".into(),
                window: None,
            });
        }
        // A crack small against its domain (the KGD's 8 m in 300 m) is a dot
        // on the whole-domain maps: each map again, framed around the crack.
        if let Some(window) = self.crack_window() {
            let zoomed: Vec<FieldMap> = maps
                .iter()
                .map(|m| FieldMap {
                    stem: format!("{}_crack", m.stem),
                    title: format!("{} (around the crack)", m.title),
                    window: Some(window),
                    ..m.clone()
                })
                .collect();
            maps.extend(zoomed);
        }
        maps
    }

    /// The current tip positions (m), by tip id.
    fn element_positions(&self) -> Option<Vec<[f64; 2]>> {
        Some((0..self.tip_count()).map(|k| self.tip_point(k)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::{CrackPath, tests::setup};

    /// The crack's window frames the polyline inside the domain, centred on
    /// it, 1.5 × its extent wide (here larger than 8 r_c), and is not made
    /// where it would cover a quarter of the domain.
    #[test]
    fn the_crack_window_frames_a_small_crack_only() {
        let model = CrackPath::new(setup());
        let [a, b] = model.crack_window().expect("a 1.4 m crack in an 8 m plate");
        let half = 0.75 * std::f64::consts::SQRT_2;
        for c in 0..2 {
            assert!((a[c] - (4.0 - half)).abs() < 1e-12, "{a:?}");
            assert!((b[c] - (4.0 + half)).abs() < 1e-12, "{b:?}");
        }
        let mut small = setup();
        small.domain.width = 4.0;
        small.domain.height = 4.0;
        for p in &mut small.domain.crack {
            p[0] -= 2.0;
            p[1] -= 2.0;
        }
        assert_eq!(CrackPath::new(small).crack_window(), None);
    }
}
