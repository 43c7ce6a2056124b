//! Structured Q9/Q4 mesh of the rectangle [0, Lx] × [0, Ly], graded towards
//! the crack line y = 0 and towards the crack mouth / tip region x ∈ [0, x_f].
//!
//! Element edges along each axis: a uniform fine zone of elements of size
//! `fine_size` up to `fine_length`, then geometrically growing elements
//! (ratio `growth`), the graded part scaled so that the last edge is exactly
//! at the end of the interval. Elements are axis-parallel rectangles, so each
//! Q9 element maps affinely onto the reference square.
//!
//! Node grid: (2·nex + 1) × (2·ney + 1) nodes, node (i, j) = j·gx + i, even i,
//! j at element corners, odd at mid-sides / centres. Displacement DOF
//! 2·node + d (d = 0: x, 1: y). Pressure nodes are the element corners,
//! numbered (j/2)·(nex + 1) + i/2.

#![allow(clippy::needless_range_loop)] // index loops mirror the element-matrix formulas

use crate::kernel::ConfigError;

use serde::{Deserialize, Serialize};

/// Grading along one axis (all lengths in m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grading {
    /// Length of the interval [0, length].
    #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
    pub length: f64,
    /// Extent of the uniform fine zone [0, fine_length].
    #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
    pub fine_length: f64,
    /// Element size in the fine zone.
    #[serde(deserialize_with = "crate::units::scalar::<_, crate::units::si::Length>")]
    pub fine_size: f64,
    /// Size ratio of consecutive elements beyond the fine zone (1 = uniform).
    #[serde(default = "d_growth")]
    pub growth: f64,
}

fn d_growth() -> f64 {
    1.2
}

/// Most elements along one axis a grading may produce.
pub const MAX_ELEMENTS_PER_AXIS: usize = 2000;

impl Grading {
    /// Uniform elements of size length/n.
    pub fn uniform(length: f64, n: usize) -> Self {
        Self {
            length,
            fine_length: length,
            fine_size: length / n as f64,
            growth: 1.0,
        }
    }

    /// Check the values; `key` names the table in messages.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        for (k, v) in [
            ("length", self.length),
            ("fine_length", self.fine_length),
            ("fine_size", self.fine_size),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::NotPositive {
                    key: format!("{key}.{k}"),
                    value: v,
                });
            }
        }
        if self.fine_length > self.length {
            return Err(ConfigError::rule(
                format!("{key}.fine_length"),
                format!(
                    "{key}.fine_length ({}) must be ≤ {key}.length ({})",
                    self.fine_length, self.length
                ),
            ));
        }
        if self.fine_size > self.fine_length {
            return Err(ConfigError::rule(
                format!("{key}.fine_size"),
                format!(
                    "{key}.fine_size ({}) must be ≤ {key}.fine_length ({})",
                    self.fine_size, self.fine_length
                ),
            ));
        }
        if !(self.growth.is_finite() && (1.0..=2.0).contains(&self.growth)) {
            return Err(ConfigError::rule(
                format!("{key}.growth"),
                format!("{key}.growth must lie in [1, 2] (got {})", self.growth),
            ));
        }
        let n = self.edges().len() - 1;
        if n > MAX_ELEMENTS_PER_AXIS {
            return Err(ConfigError::rule(
                key,
                format!(
                    "{key}: {n} elements along the axis (at most {MAX_ELEMENTS_PER_AXIS}); raise fine_size or growth"
                ),
            ));
        }
        Ok(())
    }

    /// Element edge coordinates 0 = e₀ < e₁ < … < e_n = length.
    pub fn edges(&self) -> Vec<f64> {
        let mut e = vec![0.0];
        let nf = ((self.fine_length / self.fine_size).round() as usize).max(1);
        let hf = self.fine_length / nf as f64;
        for k in 1..=nf.min(10 * MAX_ELEMENTS_PER_AXIS) {
            e.push(k as f64 * hf);
        }
        let rest = self.length - self.fine_length;
        if rest > 1e-12 * self.length {
            let mut sizes = Vec::new();
            let mut h = hf;
            let mut sum = 0.0;
            while sum < rest && sizes.len() < 10 * MAX_ELEMENTS_PER_AXIS {
                if self.growth > 1.0 {
                    h *= self.growth;
                }
                sizes.push(h);
                sum += h;
            }
            // Drop the last element if that brings the sum closer to `rest`.
            if sizes.len() > 1 && (sum - rest) > 0.5 * sizes[sizes.len() - 1] {
                sum -= sizes.pop().unwrap_or(0.0);
            }
            let scale = rest / sum;
            let mut x = self.fine_length;
            for s in sizes {
                x += s * scale;
                e.push(x);
            }
            if let Some(last) = e.last_mut() {
                *last = self.length;
            }
        }
        e
    }
}

/// The structured mesh.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Element edges along x.
    pub xs: Vec<f64>,
    /// Element edges along y.
    pub ys: Vec<f64>,
    /// Elements along x.
    pub nex: usize,
    /// Elements along y.
    pub ney: usize,
    /// Nodes per grid row, 2·nex + 1.
    pub gx: usize,
    /// Node rows, 2·ney + 1.
    pub gy: usize,
}

impl Mesh {
    /// Mesh from the two gradings.
    pub fn new(x: &Grading, y: &Grading) -> Self {
        Self::from_edges(x.edges(), y.edges())
    }

    /// Mesh from explicit element edges.
    pub fn from_edges(xs: Vec<f64>, ys: Vec<f64>) -> Self {
        let nex = xs.len() - 1;
        let ney = ys.len() - 1;
        Self {
            xs,
            ys,
            nex,
            ney,
            gx: 2 * nex + 1,
            gy: 2 * ney + 1,
        }
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.gx * self.gy
    }

    /// Number of raw displacement DOFs, 2·nodes.
    pub fn u_dofs(&self) -> usize {
        2 * self.nodes()
    }

    /// Number of pressure (corner) nodes.
    pub fn p_nodes(&self) -> usize {
        (self.nex + 1) * (self.ney + 1)
    }

    /// Number of elements.
    pub fn elements(&self) -> usize {
        self.nex * self.ney
    }

    /// Coordinate of grid column i (odd i: mid-point of its element).
    pub fn grid_x(&self, i: usize) -> f64 {
        if i.is_multiple_of(2) {
            self.xs[i / 2]
        } else {
            0.5 * (self.xs[i / 2] + self.xs[i / 2 + 1])
        }
    }

    /// Coordinate of grid row j.
    pub fn grid_y(&self, j: usize) -> f64 {
        if j.is_multiple_of(2) {
            self.ys[j / 2]
        } else {
            0.5 * (self.ys[j / 2] + self.ys[j / 2 + 1])
        }
    }

    /// Node index of grid point (i, j).
    pub fn node(&self, i: usize, j: usize) -> usize {
        j * self.gx + i
    }

    /// Position of a node.
    pub fn node_xy(&self, node: usize) -> [f64; 2] {
        [self.grid_x(node % self.gx), self.grid_y(node / self.gx)]
    }

    /// Pressure-node index of the corner grid point (i, j) (both even), `None` otherwise.
    pub fn p_node(&self, i: usize, j: usize) -> Option<usize> {
        (i.is_multiple_of(2) && j.is_multiple_of(2)).then(|| (j / 2) * (self.nex + 1) + i / 2)
    }

    /// Node index of pressure node k.
    pub fn p_node_to_node(&self, k: usize) -> usize {
        let (ci, cj) = (k % (self.nex + 1), k / (self.nex + 1));
        self.node(2 * ci, 2 * cj)
    }

    /// Size (hx, hy) of element (ex, ey).
    pub fn element_size(&self, ex: usize, ey: usize) -> (f64, f64) {
        (self.xs[ex + 1] - self.xs[ex], self.ys[ey + 1] - self.ys[ey])
    }

    /// The 9 nodes of element (ex, ey) in the Q9 order 3b + a (a along x).
    pub fn element_nodes(&self, ex: usize, ey: usize) -> [usize; 9] {
        let mut n = [0; 9];
        for b in 0..3 {
            for a in 0..3 {
                n[3 * b + a] = self.node(2 * ex + a, 2 * ey + b);
            }
        }
        n
    }

    /// The 4 pressure nodes of element (ex, ey) in the Q4 order (counter-clockwise from the lower left).
    pub fn element_p_nodes(&self, ex: usize, ey: usize) -> [usize; 4] {
        let p = |i: usize, j: usize| j * (self.nex + 1) + i;
        [p(ex, ey), p(ex + 1, ey), p(ex + 1, ey + 1), p(ex, ey + 1)]
    }

    /// Nodes on the crack line y = 0, from x = 0 to x = Lx.
    pub fn crack_line_nodes(&self) -> Vec<usize> {
        (0..self.gx).map(|i| self.node(i, 0)).collect()
    }

    /// Grid column of the corner nearest to x.
    pub fn nearest_corner_column(&self, x: f64) -> usize {
        let k = (0..self.xs.len())
            .min_by(|&a, &b| (self.xs[a] - x).abs().total_cmp(&(self.xs[b] - x).abs()))
            .unwrap_or(0);
        2 * k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grading starts uniform, grows by the ratio (up to the final
    /// scaling), is strictly increasing and ends exactly at the length.
    #[test]
    fn graded_edges() {
        let g = Grading {
            length: 10.0,
            fine_length: 1.0,
            fine_size: 0.1,
            growth: 1.25,
        };
        g.validate("x").unwrap();
        let e = g.edges();
        assert_eq!(e[0], 0.0);
        assert_eq!(*e.last().unwrap(), 10.0);
        assert!(e.windows(2).all(|w| w[1] > w[0]));
        for k in 1..=10 {
            assert!((e[k] - 0.1 * k as f64).abs() < 1e-12);
        }
        let h: Vec<f64> = e.windows(2).map(|w| w[1] - w[0]).collect();
        for w in h[10..].windows(2) {
            assert!((w[1] / w[0] - 1.25).abs() < 1e-9);
        }
        let u = Grading::uniform(2.0, 4).edges();
        assert_eq!(u, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        let bad = Grading { growth: 3.0, ..g };
        assert!(
            bad.validate("mesh.x")
                .unwrap_err()
                .to_string()
                .contains("mesh.x.growth")
        );
    }

    #[test]
    fn numbering() {
        let m = Mesh::from_edges(vec![0.0, 1.0, 3.0], vec![0.0, 2.0]);
        assert_eq!((m.gx, m.gy, m.nodes(), m.p_nodes()), (5, 3, 15, 6));
        assert_eq!(m.element_nodes(1, 0), [2, 3, 4, 7, 8, 9, 12, 13, 14]);
        assert_eq!(m.element_p_nodes(1, 0), [1, 2, 5, 4]);
        assert_eq!(m.node_xy(8), [2.0, 1.0]);
        assert_eq!(m.p_node_to_node(4), m.node(2, 2));
        assert_eq!(m.p_node(4, 2), Some(5));
    }
}
