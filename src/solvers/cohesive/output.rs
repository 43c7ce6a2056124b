//! The cohesive FEM's fields for inspection: what a station writes.
//!
//! * [`Cohesive::snapshot`]: the continuum as real cells, one VTK
//!   biquadratic quad (`VTK_BIQUADRATIC_QUAD` = 28) per Q9 element, in VTK's
//!   node order (the four corners counter-clockwise from the lower left, the
//!   mid-side nodes of the edges 0–1, 1–2, 2–3, 3–0, then the centre). Point
//!   data: `u_m` (the Q9 displacement, every node), `p_Pa` (the Q4 pressure:
//!   its nodal value at the corners, its bilinear interpolant at the mid-side
//!   and centre nodes, i.e. the mean of two or four corners, since the
//!   elements are rectangles with their mid-side nodes at the edge
//!   midpoints), `sigma1_eff_Pa`, `sigma_yy_eff_Pa` (nodal averages of the
//!   effective stress). The interpolation is exact for the Q4 field, and a
//!   bilinear field is reproduced exactly by VTK's biquadratic interpolation
//!   through those nine values, so ParaView contours the Q4 field itself; no
//!   node carries NaN.
//! * [`Cohesive::crack_snapshot`]: the crack faces, the crack line y = 0
//!   from the mouth to the tip, as quadratic edges (`VTK_QUADRATIC_EDGE` =
//!   21: the two ends, then the mid-side node) on the Q9 nodes of the line,
//!   with the opening `opening_m` (2·u_y: both faces of the symmetric
//!   crack) and the crack pressure `p_Pa`.
//! * [`Cohesive::pressure_grid`]: the Q4 pressure on the element corners, for
//!   the station's logarithmic contour map `maps/p_NNN.png` (paper Figs.
//!   16–17), windowed around the crack.

use super::{Cohesive, continuum};
use crate::output::contours::GridField;
use crate::output::fields::FieldSnapshot;

/// VTK's node order of a biquadratic quad as indices `3·b + a` into the Q9
/// element's tensor-product nodes (a along x, b along y, each 0, 1, 2).
pub const VTK_Q9_ORDER: [usize; 9] = [0, 2, 8, 6, 1, 5, 7, 3, 4];

impl Cohesive {
    /// The Q4 pressure at every Q9 node: the corner value, or the mean of
    /// the two (mid-side) or four (centre) corners around it.
    fn nodal_pressure(&self) -> Vec<f64> {
        let m = &self.sys.mesh;
        let pc = |i: usize, j: usize| self.trial_p[(j / 2) * (m.nex + 1) + i / 2];
        (0..m.nodes())
            .map(|n| {
                let (i, j) = (n % m.gx, n / m.gx);
                let (i0, i1) = (i - i % 2, i + i % 2);
                let (j0, j1) = (j - j % 2, j + j % 2);
                0.25 * (pc(i0, j0) + pc(i1, j0) + pc(i0, j1) + pc(i1, j1))
            })
            .collect()
    }

    /// The continuum as biquadratic quads with u, p and the effective
    /// stresses at every node (SI units, in the array names).
    pub fn snapshot(&self) -> FieldSnapshot {
        let m = &self.sys.mesh;
        let points: Vec<[f64; 2]> = (0..m.nodes()).map(|n| m.node_xy(n)).collect();
        let biquads = (0..m.ney)
            .flat_map(|ey| (0..m.nex).map(move |ex| (ex, ey)))
            .map(|(ex, ey)| {
                let nodes = m.element_nodes(ex, ey);
                VTK_Q9_ORDER.map(|k| nodes[k])
            })
            .collect();
        let stress = self.sys.nodal_stress(&self.trial_u);
        let s1: Vec<f64> = stress.iter().map(|s| continuum::principal(*s).0).collect();
        let syy: Vec<f64> = stress.iter().map(|s| s[1]).collect();
        let u: Vec<[f64; 2]> = (0..m.nodes())
            .map(|n| [self.trial_u[2 * n], self.trial_u[2 * n + 1]])
            .collect();
        FieldSnapshot {
            time: self.time,
            points,
            biquads,
            point_scalars: vec![
                ("p_Pa".into(), self.nodal_pressure()),
                ("sigma1_eff_Pa".into(), s1),
                ("sigma_yy_eff_Pa".into(), syy),
            ],
            point_vectors: vec![("u_m".into(), u)],
            ..FieldSnapshot::default()
        }
    }

    /// The crack faces: quadratic edges along y = 0 from the mouth to the
    /// tip, with the opening and the crack pressure at their nodes.
    pub fn crack_snapshot(&self) -> FieldSnapshot {
        let m = &self.sys.mesh;
        let last = self.i_tip.min(m.gx - 1);
        let points: Vec<[f64; 2]> = (0..=last).map(|i| [m.grid_x(i), 0.0]).collect();
        let quadratic_edges = (0..last / 2)
            .map(|k| [2 * k, 2 * k + 2, 2 * k + 1])
            .collect();
        let p = self.nodal_pressure();
        FieldSnapshot {
            time: self.time,
            points,
            quadratic_edges,
            point_scalars: vec![
                (
                    "opening_m".into(),
                    (0..=last).map(|i| self.opening(i)).collect(),
                ),
                ("p_Pa".into(), (0..=last).map(|i| p[m.node(i, 0)]).collect()),
            ],
            ..FieldSnapshot::default()
        }
    }

    /// The Q4 pressure on the element corners, windowed around the crack:
    /// x up to three times the tip's distance from the mouth (at least a
    /// tenth of the domain), y up to 0.6 of that (both within the domain).
    pub fn pressure_grid(&self) -> GridField {
        let m = &self.sys.mesh;
        let (lx, ly) = (m.xs[m.nex], m.ys[m.ney]);
        let x_tip = m.grid_x(self.i_tip.min(m.gx - 1));
        let w = (3.0 * x_tip).max(0.1 * lx).min(lx);
        GridField {
            xs: m.xs.clone(),
            ys: m.ys.clone(),
            values: self.trial_p.clone(),
            label: "p (Pa)".into(),
            window: [0.0, w, 0.0, (0.6 * w).min(ly)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::VTK_Q9_ORDER;

    #[test]
    fn vtk_order_is_corners_then_mid_sides_then_centre() {
        // (a, b) of each VTK node: corners counter-clockwise from (0, 0),
        // the mid-sides of the edges 0-1, 1-2, 2-3, 3-0, the centre.
        let ab: Vec<(usize, usize)> = VTK_Q9_ORDER.iter().map(|k| (k % 3, k / 3)).collect();
        assert_eq!(
            ab,
            [
                (0, 0),
                (2, 0),
                (2, 2),
                (0, 2),
                (1, 0),
                (2, 1),
                (1, 2),
                (0, 1),
                (1, 1)
            ]
        );
    }
}
