//! Point location in a [`TriMesh`]: which element contains a point, and
//! its area coordinates there.
//!
//! Contract:
//! * a uniform grid of buckets over the mesh's bounding box, about one
//!   bucket per element; each element is listed in every bucket its
//!   bounding box (widened by the tolerance) overlaps, in element order.
//!   Building is O(n) in the mesh size (plus the buckets a large element
//!   covers), a query O(elements per bucket);
//! * [`Locator::locate`] returns the first element of the point's bucket,
//!   in element order, whose area coordinates are all ≥ −tol: deterministic
//!   (the same mesh and point give the same element), and on an edge or a
//!   vertex shared by several elements the lowest-numbered one;
//! * the tolerance is relative (area coordinates are scale-free):
//!   [`LOCATE_TOL`] by default;
//! * a point outside every element (beyond the tolerance) gives `None`;
//!   [`Locator::nearest`] then gives the element whose most negative area
//!   coordinate is the least negative among the point's and the
//!   neighbouring buckets (a point just outside a curved or round-off
//!   boundary).

use super::mesh::TriMesh;

/// Default tolerance on the area coordinates of a located point.
pub const LOCATE_TOL: f64 = 1e-10;

/// A point locator on one mesh.
#[derive(Debug, Clone)]
pub struct Locator<'m> {
    mesh: &'m TriMesh,
    origin: [f64; 2],
    cell: [f64; 2],
    dims: [usize; 2],
    /// Bucket b's elements: `items[start[b]..start[b + 1]]`.
    start: Vec<usize>,
    items: Vec<usize>,
    tol: f64,
}

impl<'m> Locator<'m> {
    /// The locator of `mesh` with the default tolerance.
    pub fn new(mesh: &'m TriMesh) -> Self {
        Self::with_tolerance(mesh, LOCATE_TOL)
    }

    /// The locator of `mesh` accepting area coordinates ≥ −`tol`.
    pub fn with_tolerance(mesh: &'m TriMesh, tol: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for el in &mesh.elements {
            for &n in &el[..3] {
                for d in 0..2 {
                    lo[d] = lo[d].min(mesh.nodes[n][d]);
                    hi[d] = hi[d].max(mesh.nodes[n][d]);
                }
            }
        }
        let ne = mesh.elements.len().max(1);
        let span = [(hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0)];
        // About one bucket per element, square buckets.
        let side = ((span[0] * span[1]).max(f64::MIN_POSITIVE) / ne as f64).sqrt();
        let dims = [0, 1].map(|d| ((span[d] / side).ceil() as usize).clamp(1, 1 << 12));
        let cell = [0, 1].map(|d| (span[d] / dims[d] as f64).max(f64::MIN_POSITIVE));
        let mut loc = Locator {
            mesh,
            origin: lo,
            cell,
            dims,
            start: Vec::new(),
            items: Vec::new(),
            tol,
        };
        // Counting sort of (bucket, element) pairs: two passes over the elements.
        let nb = dims[0] * dims[1];
        let mut count = vec![0usize; nb + 1];
        for e in 0..mesh.elements.len() {
            loc.for_each_bucket(e, |b| count[b + 1] += 1);
        }
        for b in 0..nb {
            count[b + 1] += count[b];
        }
        let mut next = count.clone();
        let mut items = vec![0usize; count[nb]];
        for e in 0..mesh.elements.len() {
            loc.for_each_bucket(e, |b| {
                items[next[b]] = e;
                next[b] += 1;
            });
        }
        loc.start = count;
        loc.items = items;
        loc
    }

    /// The bucket indices (i, j) of `x`, clamped to the grid.
    fn bucket_of(&self, x: [f64; 2]) -> [usize; 2] {
        [0, 1].map(|d| {
            let t = ((x[d] - self.origin[d]) / self.cell[d]).floor();
            if t <= 0.0 {
                0
            } else {
                (t as usize).min(self.dims[d] - 1)
            }
        })
    }

    /// Call `f` with every bucket element `e`'s widened bounding box overlaps.
    fn for_each_bucket(&self, e: usize, mut f: impl FnMut(usize)) {
        let el = &self.mesh.elements[e];
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &n in &el[..3] {
            for d in 0..2 {
                lo[d] = lo[d].min(self.mesh.nodes[n][d]);
                hi[d] = hi[d].max(self.mesh.nodes[n][d]);
            }
        }
        // Widen by the tolerance times the element's size (area coordinates are relative).
        let pad = [0, 1].map(|d| self.tol * (hi[d] - lo[d]).max(hi[1 - d] - lo[1 - d]));
        let a = self.bucket_of([lo[0] - pad[0], lo[1] - pad[1]]);
        let b = self.bucket_of([hi[0] + pad[0], hi[1] + pad[1]]);
        for j in a[1]..=b[1] {
            for i in a[0]..=b[0] {
                f(j * self.dims[0] + i);
            }
        }
    }

    /// The elements listed in bucket (i, j).
    fn bucket(&self, ij: [usize; 2]) -> &[usize] {
        let b = ij[1] * self.dims[0] + ij[0];
        &self.items[self.start[b]..self.start[b + 1]]
    }

    /// The mesh located in.
    pub fn mesh(&self) -> &'m TriMesh {
        self.mesh
    }

    /// The first element (in element order) containing `x` within the
    /// tolerance, and the area coordinates of `x` in it.
    pub fn locate(&self, x: [f64; 2]) -> Option<(usize, [f64; 3])> {
        self.locate_where(x, |_| true)
    }

    /// [`Locator::locate`] among the elements `accept` admits.
    pub fn locate_where(
        &self,
        x: [f64; 2],
        mut accept: impl FnMut(usize) -> bool,
    ) -> Option<(usize, [f64; 3])> {
        for &e in self.bucket(self.bucket_of(x)) {
            let l = self.mesh.triangle(e).area_coordinates(x);
            if l.iter().all(|&v| v >= -self.tol) && accept(e) {
                return Some((e, l));
            }
        }
        None
    }

    /// The element whose most negative area coordinate at `x` is the least
    /// negative, among the point's bucket and its eight neighbours (ties:
    /// the lowest element), with those coordinates; `None` for an empty mesh.
    pub fn nearest(&self, x: [f64; 2]) -> Option<(usize, [f64; 3])> {
        let [bi, bj] = self.bucket_of(x);
        let mut best: Option<(f64, usize, [f64; 3])> = None;
        for j in bj.saturating_sub(1)..=(bj + 1).min(self.dims[1] - 1) {
            for i in bi.saturating_sub(1)..=(bi + 1).min(self.dims[0] - 1) {
                for &e in self.bucket([i, j]) {
                    let l = self.mesh.triangle(e).area_coordinates(x);
                    let worst = l.iter().copied().fold(f64::INFINITY, f64::min);
                    let better = match best {
                        None => true,
                        Some((w, be, _)) => worst > w || (worst == w && e < be),
                    };
                    if better {
                        best = Some((worst, e, l));
                    }
                }
            }
        }
        best.map(|(_, e, l)| (e, l))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::tri::mesh::{CrackedDomain, MeshSizing, generate};

    fn mesh() -> TriMesh {
        let domain = CrackedDomain {
            width: 3.0,
            height: 2.0,
            crack: vec![[1.0, 1.0], [2.0, 1.3]],
        };
        let sizing = MeshSizing {
            h_tip: 0.02,
            h_crack: 0.05,
            h_far: 0.5,
            grading: 0.3,
            min_angle_deg: 25.0,
        };
        generate(&domain, &sizing).unwrap()
    }

    /// Every element's centroid and a point inside near each corner are
    /// found in that element (interior points lie in exactly one); the
    /// area coordinates reproduce the point; nodes are found in an element
    /// that has them; points outside give `None` and a nearest element.
    #[test]
    fn points_are_found_in_their_element() {
        let m = mesh();
        let loc = Locator::new(&m);
        for e in 0..m.elements.len() {
            let t = m.triangle(e);
            for l in [[1.0 / 3.0; 3], [0.9, 0.05, 0.05], [0.1, 0.1, 0.8]] {
                let x = t.point(l);
                let (found, got) = loc.locate(x).expect("inside");
                assert_eq!(found, e, "point {x:?}");
                for k in 0..3 {
                    assert!((got[k] - l[k]).abs() < 1e-12);
                }
            }
        }
        for (n, x) in m.nodes.iter().enumerate() {
            let (e, l) = loc.locate(*x).expect("a node is in the mesh");
            let y = m.triangle(e).point(l);
            assert!((y[0] - x[0]).abs() < 1e-13 && (y[1] - x[1]).abs() < 1e-13);
            // A node lies on its element's closure: the nearest corner or edge.
            assert!(l.iter().any(|&v| v.abs() < 1e-9), "node {n}");
        }
        assert!(loc.locate([3.5, 1.0]).is_none());
        assert!(loc.locate([-1e-3, 0.5]).is_none());
        let (e, l) = loc.nearest([-1e-9, 0.5]).unwrap();
        assert!(
            l.iter().copied().fold(f64::INFINITY, f64::min) > -1e-6,
            "{l:?}"
        );
        let c = m.triangle(e).point([1.0 / 3.0; 3]);
        assert!(c[0] < 0.5);
    }

    /// The located element is the lowest-numbered one containing the point
    /// (the brute-force answer), whatever the query order.
    #[test]
    fn location_is_the_lowest_containing_element() {
        let m = mesh();
        let loc = Locator::new(&m);
        let mut pts: Vec<[f64; 2]> = (0..500)
            .map(|i| {
                let t = f64::from(i);
                [1.5 + 1.4 * (0.37 * t).sin(), 1.0 + 0.9 * (0.61 * t).cos()]
            })
            .collect();
        // Nodes: on edges and vertices shared by several elements.
        pts.extend(m.nodes.iter().step_by(7));
        let brute = |x: [f64; 2]| {
            (0..m.elements.len()).find(|&e| {
                m.triangle(e)
                    .area_coordinates(x)
                    .iter()
                    .all(|&v| v >= -LOCATE_TOL)
            })
        };
        let fwd: Vec<_> = pts.iter().map(|&x| loc.locate(x).map(|f| f.0)).collect();
        let rev: Vec<_> = pts
            .iter()
            .rev()
            .map(|&x| loc.locate(x).map(|f| f.0))
            .collect();
        for (i, (f, r)) in fwd.iter().zip(rev.iter().rev()).enumerate() {
            assert_eq!(f, r);
            assert_eq!(*f, brute(pts[i]), "point {:?}", pts[i]);
            assert!(f.is_some());
        }
    }
}
