//! [`generate`]: a P2 triangle mesh of the rectangle [0, W] × [0, H] cut by a
//! crack polyline.
//!
//! Steps (each deterministic):
//! 1. a constrained Delaunay triangulation (`spade`) of the four corners and
//!    the crack's vertices, the crack's segments as constraint edges;
//! 2. Ruppert refinement to the angle limit, then, while a triangle is larger
//!    than the size field allows (area > √3/4 · h(centroid)²), its centroid
//!    is inserted and the refinement repeated: the size field
//!    h(x) = min(h_tip + g·d_tip(x), h_crack + g·d_crack(x), h_far) grades
//!    the mesh towards the tips and along the crack (d: distances to the
//!    nearest tip and to the crack, g: the grading slope);
//! 3. P2 numbering: the triangulation's vertices in index order, then one
//!    extra copy of every vertex on the crack's interior for its second
//!    side, then one mid-edge node per edge in edge-index order (two for a
//!    crack edge, one per side).
//!
//! [`generate`]'s refinement splits constraint edges into shorter constraint
//! edges; [`generate_subdivided`] instead inserts fixed stations on every
//! segment (its sub-edges the constraints) and forbids the refinement to
//! split them, so that a segment's crack edges do not change from one
//! remesh to the next (exact history and transfer along the crack). Either
//! way each crack segment is a chain of mesh edges ([`TriMesh::crack_edges`],
//! in the polyline's order). The side of a crack face is `plus` to the left of the
//! polyline's direction, `minus` to its right. A crack end inside the
//! domain is a tip (one node shared by both faces); a crack end on the
//! boundary is a mouth (two nodes).

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (corners k, k + 1, k + 2)

use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};

use super::p2::Triangle;

/// The cracked rectangle to mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct CrackedDomain {
    /// Width W (x from 0 to W).
    pub width: f64,
    /// Height H (y from 0 to H).
    pub height: f64,
    /// Vertices of the crack polyline (empty: an uncracked rectangle).
    pub crack: Vec<[f64; 2]>,
}

/// Element size control (lengths in the domain's unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshSizing {
    /// Element size at a crack tip.
    pub h_tip: f64,
    /// Element size along the crack.
    pub h_crack: f64,
    /// Largest element size (far from the crack).
    pub h_far: f64,
    /// Slope g of the size with the distance (h grows by g per unit distance).
    pub grading: f64,
    /// Minimum interior angle the refinement enforces, in degrees (≤ 30).
    pub min_angle_deg: f64,
}

impl MeshSizing {
    /// The target element size at distance `d_tip` from the nearest tip and
    /// `d_crack` from the crack.
    pub fn size(&self, d_tip: f64, d_crack: f64) -> f64 {
        (self.h_tip + self.grading * d_tip)
            .min(self.h_crack + self.grading * d_crack)
            .min(self.h_far)
    }
}

/// Which side of the rectangle a boundary edge lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// y = 0.
    Bottom,
    /// x = W.
    Right,
    /// y = H.
    Top,
    /// x = 0.
    Left,
}

/// An edge on the outer boundary, its nodes (corner, mid, corner) ordered
/// counter-clockwise around the domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryEdge {
    /// Corner, mid-edge, corner node.
    pub nodes: [usize; 3],
    /// The rectangle's side.
    pub side: Side,
}

/// A mesh edge on the crack: its nodes on each face, along the polyline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrackEdge {
    /// Index of the crack segment it lies on.
    pub segment: usize,
    /// Nodes (start, mid, end) on the face to the left of the polyline.
    pub plus: [usize; 3],
    /// Nodes (start, mid, end) on the face to the right.
    pub minus: [usize; 3],
    /// The element on the left.
    pub plus_element: usize,
    /// The element on the right.
    pub minus_element: usize,
}

/// A crack tip: an end of the polyline inside the domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tip {
    /// Its node.
    pub node: usize,
    /// Its position.
    pub point: [f64; 2],
    /// Unit vector along the crack's last segment, pointing out of the crack.
    pub direction: [f64; 2],
}

/// A P2 triangle mesh of a cracked rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Node positions: corner nodes first (`corner_count`), then mid-edge nodes.
    pub nodes: Vec<[f64; 2]>,
    /// Number of corner (P1) nodes, duplicates on the crack included.
    pub corner_count: usize,
    /// Elements: corners 0, 1, 2 counter-clockwise, mid-edge nodes 3 (0–1), 4 (1–2), 5 (2–0).
    pub elements: Vec<[usize; 6]>,
    /// The crack's mesh edges in polyline order.
    pub crack_edges: Vec<CrackEdge>,
    /// The outer boundary's edges.
    pub boundary_edges: Vec<BoundaryEdge>,
    /// The crack tips (polyline ends inside the domain), start end first.
    pub tips: Vec<Tip>,
    /// The smallest interior angle of the mesh, in degrees.
    pub min_angle_deg: f64,
}

/// Why a mesh could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A size or dimension that is not a positive finite number.
    #[error("{what} = {value} must be a positive finite number")]
    BadSize {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A crack vertex outside the rectangle.
    #[error("crack vertex {index} at ({x}, {y}) lies outside the domain")]
    Outside {
        /// The vertex.
        index: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// A crack segment of zero length, or one crossing another.
    #[error("crack segment {index} is degenerate or crosses another segment")]
    BadSegment {
        /// The segment.
        index: usize,
    },
    /// The refinement ran out of its vertex budget.
    #[error(
        "the refinement did not finish within {budget} vertices (sizes too small for the domain?)"
    )]
    Budget {
        /// The vertex budget.
        budget: usize,
    },
    /// The triangulation refused a point.
    #[error("the triangulation refused a point: {0}")]
    Insertion(String),
    /// A fixed boundary point that is not on the boundary.
    #[error("the fixed boundary point ({x}, {y}) is not on the rectangle's boundary")]
    NotOnBoundary {
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// A fixed subdivision that does not list one station set per crack segment.
    #[error("the crack has {segments} segments but {given} station lists")]
    Stations {
        /// Segments of the polyline.
        segments: usize,
        /// Station lists given.
        given: usize,
    },
}

/// Most vertices a mesh may have.
pub const MAX_VERTICES: usize = 2_000_000;

pub(super) type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// Distance from `p` to the segment a–b.
pub fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a[0] + t * dx, a[1] + t * dy);
    ((p[0] - qx).powi(2) + (p[1] - qy).powi(2)).sqrt()
}

impl CrackedDomain {
    /// True when `p` lies on the outer boundary (within `tol`).
    pub(super) fn on_boundary(&self, p: [f64; 2], tol: f64) -> bool {
        p[0] <= tol || p[1] <= tol || p[0] >= self.width - tol || p[1] >= self.height - tol
    }

    /// The polyline's vertices that are tips (ends inside the domain, not on
    /// its boundary), start end first: `[0, n − 1]` for a crack inside,
    /// `[n − 1]` for an edge notch from its start, none for no crack.
    pub fn tip_vertices(&self) -> Vec<usize> {
        let tol = 1e-12 * self.width.max(self.height);
        self.tip_ends(tol).into_iter().map(|(i, _)| i).collect()
    }

    /// The crack ends inside the domain (tips): (vertex index, direction out of the crack).
    pub(super) fn tip_ends(&self, tol: f64) -> Vec<(usize, [f64; 2])> {
        let c = &self.crack;
        if c.len() < 2 {
            return Vec::new();
        }
        let unit = |from: [f64; 2], to: [f64; 2]| {
            let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
            let l = (dx * dx + dy * dy).sqrt();
            [dx / l, dy / l]
        };
        let last = c.len() - 1;
        [(0, unit(c[1], c[0])), (last, unit(c[last - 1], c[last]))]
            .into_iter()
            .filter(|&(i, _)| !self.on_boundary(c[i], tol))
            .collect()
    }

    /// Distances from `p` to the nearest tip and to the crack (∞ when none).
    pub(super) fn distances(&self, p: [f64; 2], tips: &[(usize, [f64; 2])]) -> (f64, f64) {
        let d_tip = tips
            .iter()
            .map(|&(i, _)| {
                ((p[0] - self.crack[i][0]).powi(2) + (p[1] - self.crack[i][1]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        let d_crack = self
            .crack
            .windows(2)
            .map(|s| segment_distance(p, s[0], s[1]))
            .fold(f64::INFINITY, f64::min);
        (d_tip, d_crack)
    }
}

pub(super) fn check_positive(what: &'static str, value: f64) -> Result<(), MeshError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MeshError::BadSize { what, value })
    }
}

/// Equilateral-triangle area of edge h: the area bound for the size h.
pub(super) fn area_of_size(h: f64) -> f64 {
    0.25 * 3f64.sqrt() * h * h
}

/// Mesh `domain` with element sizes from `sizing` (module docs: the steps);
/// the refinement may split the crack's segments.
pub fn generate(domain: &CrackedDomain, sizing: &MeshSizing) -> Result<TriMesh, MeshError> {
    generate_with(domain, None, sizing)
}

/// Mesh `domain` with the crack's subdivision fixed: segment i is the chain
/// of mesh edges through its interior `stations[i]` (in order from its
/// start, e.g. from [`subdivide_segment`]), which the refinement does not
/// split (spade's `keep_constraint_edges`); the rest of the mesh is graded
/// as by [`generate`]. Two meshes of polylines that share a segment and its
/// stations have the same crack edges on it, node for node.
///
/// `boundary` are points of the outer boundary that become vertices too
/// (each snapped onto its side, within 10⁻⁹ of the domain's size): with the
/// previous mesh's boundary vertices ([`TriMesh::boundary_vertices`]) the
/// new boundary subdivision refines the old one, so a P2 trace on the
/// boundary is transferred exactly.
pub fn generate_subdivided(
    domain: &CrackedDomain,
    stations: &[Vec<[f64; 2]>],
    boundary: &[[f64; 2]],
    sizing: &MeshSizing,
) -> Result<TriMesh, MeshError> {
    let segments = domain.crack.len().saturating_sub(1);
    if stations.len() != segments {
        return Err(MeshError::Stations {
            segments,
            given: stations.len(),
        });
    }
    generate_with(domain, Some((stations, boundary)), sizing)
}

/// The interior stations of the segment a–b: the fixed subdivision of a
/// crack segment at the size field's crack sizes, graded from both ends.
///
/// The spacing is h(s) = min(h_tip + g·min(s, L − s), h_crack, h_far) at
/// arc length s from a (an end of a segment is a tip, or was one when the
/// segment was made). With Φ(s) = ∫₀ˢ ds′/h(s′) the element count up to s,
/// the segment gets N = ⌈Φ(L)⌉ edges and station k sits where
/// Φ(s) = k Φ(L)/N, so every edge is at most h where it lies (closed form:
/// Φ grows as ln(h(s)/h_tip)/g on the graded part, linearly beyond).
pub fn subdivide_segment(a: [f64; 2], b: [f64; 2], sizing: &MeshSizing) -> Vec<[f64; 2]> {
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let (h0, g) = (sizing.h_tip, sizing.grading);
    let h1 = sizing.h_crack.min(sizing.h_far).max(h0);
    // One half of the symmetric count: Φ_half(s) for s ≤ L/2.
    let graded_end = (h1 - h0) / g;
    let phi_half = |s: f64| {
        if s <= graded_end {
            ((h0 + g * s) / h0).ln() / g
        } else {
            (h1 / h0).ln() / g + (s - graded_end) / h1
        }
    };
    let inverse_half = |phi: f64| {
        let at_end = (h1 / h0).ln() / g;
        if phi <= at_end {
            h0 * ((g * phi).exp() - 1.0) / g
        } else {
            graded_end + (phi - at_end) * h1
        }
    };
    let half = phi_half(0.5 * len);
    let total = 2.0 * half;
    let n = (total.ceil() as usize).max(1);
    (1..n)
        .map(|k| {
            let phi = k as f64 * total / n as f64;
            let s = if phi <= half {
                inverse_half(phi)
            } else {
                len - inverse_half(total - phi)
            };
            let t = s / len;
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        })
        .collect()
}

/// The fixed vertices of [`generate_subdivided`]: the crack's stations per
/// segment and the boundary points.
type Fixed<'a> = (&'a [Vec<[f64; 2]>], &'a [[f64; 2]]);

/// The common path of [`generate`] and [`generate_subdivided`].
fn generate_with(
    domain: &CrackedDomain,
    stations: Option<Fixed>,
    sizing: &MeshSizing,
) -> Result<TriMesh, MeshError> {
    check_positive("width", domain.width)?;
    check_positive("height", domain.height)?;
    check_positive("h_tip", sizing.h_tip)?;
    check_positive("h_crack", sizing.h_crack)?;
    check_positive("h_far", sizing.h_far)?;
    check_positive("grading", sizing.grading)?;
    check_positive("min_angle_deg", sizing.min_angle_deg)?;
    let scale = domain.width.max(domain.height);
    let tol = 1e-12 * scale;
    for (index, p) in domain.crack.iter().enumerate() {
        let inside = p[0] >= -tol
            && p[1] >= -tol
            && p[0] <= domain.width + tol
            && p[1] <= domain.height + tol;
        if !inside || !p[0].is_finite() || !p[1].is_finite() {
            return Err(MeshError::Outside {
                index,
                x: p[0],
                y: p[1],
            });
        }
    }
    let tips = domain.tip_ends(tol);
    let mut cdt = build_constrained(domain, stations)?;
    refine_to_size(&mut cdt, domain, sizing, &tips, stations.is_some())?;
    Ok(number_p2(&cdt, domain, &tips, tol))
}

/// Step 1: corners, crack vertices (and the fixed stations), crack segments
/// (or their sub-edges between stations) as constraints.
fn build_constrained(domain: &CrackedDomain, fixed: Option<Fixed>) -> Result<Cdt, MeshError> {
    let mut cdt = Cdt::new();
    let insert = |cdt: &mut Cdt, p: [f64; 2]| {
        cdt.insert(Point2::new(p[0], p[1]))
            .map_err(|e| MeshError::Insertion(format!("{e:?}")))
    };
    let (w, h) = (domain.width, domain.height);
    for p in [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]] {
        insert(&mut cdt, p)?;
    }
    let snap_tol = 1e-9 * w.max(h);
    for &p in fixed.map_or(&[][..], |f| f.1) {
        let snap = |v: f64, hi: f64| {
            if v.abs() <= snap_tol {
                0.0
            } else if (v - hi).abs() <= snap_tol {
                hi
            } else {
                v
            }
        };
        let q = [snap(p[0], w), snap(p[1], h)];
        let on_side = q[0] == 0.0 || q[0] == w || q[1] == 0.0 || q[1] == h;
        if !on_side || !(0.0..=w).contains(&q[0]) || !(0.0..=h).contains(&q[1]) {
            return Err(MeshError::NotOnBoundary { x: p[0], y: p[1] });
        }
        insert(&mut cdt, q)?;
    }
    let handles: Vec<_> = domain
        .crack
        .iter()
        .map(|&p| insert(&mut cdt, p))
        .collect::<Result<_, _>>()?;
    for (index, pair) in handles.windows(2).enumerate() {
        let mut chain = vec![pair[0]];
        for &p in fixed.map_or(&[][..], |f| &f.0[index][..]) {
            chain.push(insert(&mut cdt, p)?);
        }
        chain.push(pair[1]);
        for link in chain.windows(2) {
            if link[0] == link[1] || !cdt.can_add_constraint(link[0], link[1]) {
                return Err(MeshError::BadSegment { index });
            }
            cdt.add_constraint(link[0], link[1]);
        }
    }
    Ok(cdt)
}

/// Step 2: refine to the angle limit and the graded size field.
fn refine_to_size(
    cdt: &mut Cdt,
    domain: &CrackedDomain,
    sizing: &MeshSizing,
    tips: &[(usize, [f64; 2])],
    keep_crack: bool,
) -> Result<(), MeshError> {
    let params = |vertices: usize| {
        let budget = MAX_VERTICES.saturating_sub(vertices);
        let p = RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(sizing.min_angle_deg))
            .with_max_allowed_area(area_of_size(sizing.h_far))
            .with_max_additional_vertices(budget);
        if keep_crack {
            p.keep_constraint_edges()
        } else {
            p
        }
    };
    loop {
        let p = params(cdt.num_vertices());
        if !cdt.refine(p).refinement_complete {
            return Err(MeshError::Budget {
                budget: MAX_VERTICES,
            });
        }
        let too_large: Vec<Point2<f64>> = cdt
            .inner_faces()
            .filter_map(|f| {
                let c = f.center();
                let (d_tip, d_crack) = domain.distances([c.x, c.y], tips);
                (f.area() > area_of_size(sizing.size(d_tip, d_crack))).then_some(c)
            })
            .collect();
        if too_large.is_empty() {
            return Ok(());
        }
        if cdt.num_vertices() + too_large.len() > MAX_VERTICES {
            return Err(MeshError::Budget {
                budget: MAX_VERTICES,
            });
        }
        for c in too_large {
            cdt.insert(c)
                .map_err(|e| MeshError::Insertion(format!("{e:?}")))?;
        }
    }
}

/// Angle of the vector b − a, in (−π, π].
fn angle_of(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[1] - a[1]).atan2(b[0] - a[0])
}

/// Step 3: P2 nodes, crack-face duplicates, crack and boundary edges.
pub(super) fn number_p2(
    cdt: &Cdt,
    domain: &CrackedDomain,
    tips: &[(usize, [f64; 2])],
    tol: f64,
) -> TriMesh {
    let pos = |v: spade::handles::FixedVertexHandle| {
        let p = cdt.vertex(v).position();
        [p.x, p.y]
    };
    let nv = cdt.num_vertices();
    let mut nodes: Vec<[f64; 2]> = (0..nv)
        .map(|i| pos(spade::handles::FixedVertexHandle::from_index(i)))
        .collect();
    // Crack edges: the constraint edges, each with its segment and its
    // direction along the polyline.
    let segments: Vec<[[f64; 2]; 2]> = domain.crack.windows(2).map(|s| [s[0], s[1]]).collect();
    let seg_len: Vec<f64> = segments
        .iter()
        .map(|s| ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt())
        .collect();
    let on_crack = 1e3 * tol;
    let param = |seg: usize, p: [f64; 2]| {
        let s = segments[seg];
        ((p[0] - s[0][0]) * (s[1][0] - s[0][0]) + (p[1] - s[0][1]) * (s[1][1] - s[0][1]))
            / (seg_len[seg] * seg_len[seg])
    };
    // (undirected edge index, segment, from vertex, to vertex, parameter of from).
    let mut crack: Vec<(usize, usize, usize, usize, f64)> = Vec::new();
    let mut crack_neighbours: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for e in cdt.undirected_edges() {
        if !e.is_constraint_edge() {
            continue;
        }
        let [a, b] = e.vertices().map(|v| v.fix().index());
        let (pa, pb) = (nodes[a], nodes[b]);
        let mid = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])];
        let Some(seg) = (0..segments.len()).min_by(|&i, &j| {
            segment_distance(mid, segments[i][0], segments[i][1]).total_cmp(&segment_distance(
                mid,
                segments[j][0],
                segments[j][1],
            ))
        }) else {
            continue;
        };
        // A constraint off the crack (the fixed patch boundary of a local
        // remesh, `super::local`) is an ordinary edge.
        let on = |p: [f64; 2]| segment_distance(p, segments[seg][0], segments[seg][1]) <= on_crack;
        if !(on(pa) && on(pb) && on(mid)) {
            continue;
        }
        let (ta, tb) = (param(seg, pa), param(seg, pb));
        let (from, to, t) = if ta < tb { (a, b, ta) } else { (b, a, tb) };
        crack.push((e.fix().index(), seg, from, to, t));
        crack_neighbours[a].push(b);
        crack_neighbours[b].push(a);
    }
    crack.sort_by(|x, y| x.1.cmp(&y.1).then(x.4.total_cmp(&y.4)));
    let is_crack_edge = {
        let mut flags = vec![false; cdt.num_undirected_edges()];
        for c in &crack {
            flags[c.0] = true;
        }
        flags
    };
    // Sector separators at each crack vertex: the crack edges' angles, plus
    // the outward normal at a boundary vertex (the exterior).
    let separators: Vec<Vec<f64>> = (0..nv)
        .map(|v| {
            let p = nodes[v];
            let mut s: Vec<f64> = crack_neighbours[v]
                .iter()
                .map(|&n| angle_of(p, nodes[n]))
                .collect();
            if !s.is_empty() && domain.on_boundary(p, tol) {
                let outward: [f64; 2] = if p[1] <= tol {
                    [0.0, -1.0]
                } else if p[0] >= domain.width - tol {
                    [1.0, 0.0]
                } else if p[1] >= domain.height - tol {
                    [0.0, 1.0]
                } else {
                    [-1.0, 0.0]
                };
                s.push(outward[1].atan2(outward[0]));
            }
            s.sort_by(f64::total_cmp);
            s
        })
        .collect();
    // Sector of direction `phi` at vertex v: the number of separators below it (cyclic: the last sector wraps into 0).
    let sector = |v: usize, phi: f64| {
        let s = &separators[v];
        if s.len() < 2 {
            return 0;
        }
        let k = s.iter().take_while(|&&a| a < phi).count();
        if k == s.len() { 0 } else { k }
    };
    // Copies: (vertex, sector) → node; sector 0 is the vertex itself.
    let mut copy_of: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nv];
    let faces: Vec<_> = cdt.inner_faces().collect();
    let face_sector: Vec<[usize; 3]> = faces
        .iter()
        .map(|f| {
            let vs = f.vertices().map(|v| v.fix().index());
            let c = f.center();
            let secs = vs.map(|v| sector(v, angle_of(nodes[v], [c.x, c.y])));
            for k in 0..3 {
                if secs[k] != 0 && !copy_of[vs[k]].iter().any(|(s, _)| *s == secs[k]) {
                    copy_of[vs[k]].push((secs[k], usize::MAX));
                }
            }
            secs
        })
        .collect();
    // Number the copies in vertex order, sectors ascending.
    for (v, copies) in copy_of.iter_mut().enumerate() {
        copies.sort_by_key(|(s, _)| *s);
        for c in copies.iter_mut() {
            c.1 = nodes.len();
            nodes.push(nodes[v]);
        }
    }
    let corner_count = nodes.len();
    let node_of = |v: usize, sec: usize| {
        if sec == 0 {
            v
        } else {
            copy_of[v]
                .iter()
                .find(|(s, _)| *s == sec)
                .expect("copy numbered")
                .1
        }
    };
    // Mid-edge nodes: one per edge, a second for a crack edge.
    let ne = cdt.num_undirected_edges();
    let edge_handles: Vec<_> = cdt.fixed_undirected_edges().collect();
    let mut mid = vec![[usize::MAX; 2]; ne];
    for e in cdt.undirected_edges() {
        let i = e.fix().index();
        let [a, b] = e.vertices().map(|v| v.fix().index());
        let m = [
            0.5 * (nodes[a][0] + nodes[b][0]),
            0.5 * (nodes[a][1] + nodes[b][1]),
        ];
        mid[i][0] = nodes.len();
        nodes.push(m);
        if is_crack_edge[i] {
            mid[i][1] = nodes.len();
            nodes.push(m);
        }
    }
    // The directed crack edge from → to, whose face (to its left) is the plus face.
    let forward = |ui: usize, from: usize| {
        let [d0, d1] = edge_handles[ui]
            .directed_edges()
            .map(|d| cdt.directed_edge(d));
        if d0.from().fix().index() == from {
            d0
        } else {
            d1
        }
    };
    let mut plus_face_of = vec![usize::MAX; ne];
    for c in &crack {
        if let Some(f) = forward(c.0, c.2).face().as_inner() {
            plus_face_of[c.0] = f.fix().index();
        }
    }
    let mut elements = Vec::with_capacity(faces.len());
    let mut element_of_face = vec![usize::MAX; cdt.num_all_faces()];
    let mut min_angle = f64::INFINITY;
    for (fi, f) in faces.iter().enumerate() {
        let vs = f.vertices().map(|v| v.fix().index());
        let mut el = [0usize; 6];
        for k in 0..3 {
            el[k] = node_of(vs[k], face_sector[fi][k]);
        }
        let edges = f.adjacent_edges();
        for (k, de) in edges.iter().enumerate() {
            let ui = de.as_undirected().fix().index();
            let side = if is_crack_edge[ui] && plus_face_of[ui] != f.fix().index() {
                1
            } else {
                0
            };
            el[3 + k] = mid[ui][side];
        }
        let t = Triangle::new([nodes[el[0]], nodes[el[1]], nodes[el[2]]]);
        min_angle = min_angle.min(min_interior_angle(&t));
        element_of_face[f.fix().index()] = fi;
        elements.push(el);
    }
    // Crack edges in polyline order, with each face's nodes.
    let local = |el: &[usize; 6], v: usize, copies: &[(usize, usize)]| {
        (0..3)
            .find(|&k| el[k] == v || copies.iter().any(|&(_, id)| id == el[k]))
            .expect("crack vertex in its element")
    };
    let crack_edges = crack
        .iter()
        .map(|&(ui, seg, from, to, _)| {
            let fwd = forward(ui, from);
            let plus_f = fwd
                .face()
                .as_inner()
                .expect("crack edge inside")
                .fix()
                .index();
            let minus_f = fwd
                .rev()
                .face()
                .as_inner()
                .expect("crack edge inside")
                .fix()
                .index();
            let (pe, me) = (element_of_face[plus_f], element_of_face[minus_f]);
            let side_nodes = |el: usize, m: usize| {
                let n = &elements[el];
                let a = n[local(n, from, &copy_of[from])];
                let b = n[local(n, to, &copy_of[to])];
                [a, mid[ui][m], b]
            };
            CrackEdge {
                segment: seg,
                plus: side_nodes(pe, 0),
                minus: side_nodes(me, 1),
                plus_element: pe,
                minus_element: me,
            }
        })
        .collect();
    // Boundary: hull edges, oriented with the domain on their left.
    let mut boundary_edges = Vec::new();
    for e in cdt.undirected_edges() {
        if !e.is_part_of_convex_hull() {
            continue;
        }
        let [d0, d1] = e.fix().directed_edges().map(|d| cdt.directed_edge(d));
        let inner = if d0.face().as_inner().is_some() {
            d0
        } else {
            d1
        };
        let f = inner
            .face()
            .as_inner()
            .expect("hull edge has an inner face");
        let el = &elements[element_of_face[f.fix().index()]];
        let (a, b) = (inner.from().fix().index(), inner.to().fix().index());
        let na = el[local(el, a, &copy_of[a])];
        let nb = el[local(el, b, &copy_of[b])];
        let m = [
            0.5 * (nodes[a][0] + nodes[b][0]),
            0.5 * (nodes[a][1] + nodes[b][1]),
        ];
        let side = if m[1] <= tol {
            Side::Bottom
        } else if m[0] >= domain.width - tol {
            Side::Right
        } else if m[1] >= domain.height - tol {
            Side::Top
        } else {
            Side::Left
        };
        boundary_edges.push(BoundaryEdge {
            nodes: [na, mid[e.fix().index()][0], nb],
            side,
        });
    }
    let tips = tips
        .iter()
        .map(|&(i, direction)| {
            let p = domain.crack[i];
            let node = (0..nv)
                .min_by(|&a, &b| {
                    let da = (nodes[a][0] - p[0]).powi(2) + (nodes[a][1] - p[1]).powi(2);
                    let db = (nodes[b][0] - p[0]).powi(2) + (nodes[b][1] - p[1]).powi(2);
                    da.total_cmp(&db)
                })
                .expect("a mesh has vertices");
            Tip {
                node,
                point: p,
                direction,
            }
        })
        .collect();
    TriMesh {
        nodes,
        corner_count,
        elements,
        crack_edges,
        boundary_edges,
        tips,
        min_angle_deg: min_angle,
    }
}

/// The smallest interior angle of a triangle, in degrees.
pub fn min_interior_angle(t: &Triangle) -> f64 {
    let c = t.corners;
    (0..3)
        .map(|k| {
            let (p, q, r) = (c[k], c[(k + 1) % 3], c[(k + 2) % 3]);
            let (u, v) = ([q[0] - p[0], q[1] - p[1]], [r[0] - p[0], r[1] - p[1]]);
            let cos = (u[0] * v[0] + u[1] * v[1])
                / ((u[0] * u[0] + u[1] * u[1]).sqrt() * (v[0] * v[0] + v[1] * v[1]).sqrt());
            cos.clamp(-1.0, 1.0).acos().to_degrees()
        })
        .fold(f64::INFINITY, f64::min)
}

impl TriMesh {
    /// The positions of the outer boundary's corner nodes (one per vertex,
    /// in boundary-edge order; a mouth's two copies give one position).
    pub fn boundary_vertices(&self) -> Vec<[f64; 2]> {
        let mut out: Vec<[f64; 2]> = Vec::with_capacity(self.boundary_edges.len());
        for b in &self.boundary_edges {
            let p = self.nodes[b.nodes[0]];
            if !out.contains(&p) {
                out.push(p);
            }
        }
        out
    }

    /// A P1 field on the corner nodes (`corner`, one value per corner
    /// node) at every node: a corner its own value, a mid-edge node the mean
    /// of its edge's two corners.
    pub fn corner_field_at_nodes(&self, corner: &[f64]) -> Vec<f64> {
        let mut nodal = vec![0.0; self.nodes.len()];
        nodal[..corner.len()].copy_from_slice(corner);
        for el in &self.elements {
            for (m, [a, b]) in crate::numerics::tri::p2::EDGE_CORNERS.iter().enumerate() {
                nodal[el[3 + m]] = 0.5 * (corner[el[*a]] + corner[el[*b]]);
            }
        }
        nodal
    }

    /// The straight-sided triangle of element `e`.
    pub fn triangle(&self, e: usize) -> Triangle {
        let el = &self.elements[e];
        Triangle::new([self.nodes[el[0]], self.nodes[el[1]], self.nodes[el[2]]])
    }

    /// The size of element `e` as the mesher's size field bounds it: the
    /// side h of the equilateral triangle of the element's area (the
    /// refinement's area bound is that of h, `area_of_size`).
    pub fn element_area_size(&self, e: usize) -> f64 {
        (self.triangle(e).area / area_of_size(1.0)).sqrt()
    }

    /// The longest edge of element `e`.
    pub fn element_size(&self, e: usize) -> f64 {
        let c = self.triangle(e).corners;
        (0..3)
            .map(|k| {
                let (p, q) = (c[k], c[(k + 1) % 3]);
                ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt()
            })
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn centre_crack(angle_deg: f64) -> CrackedDomain {
        let (c, s) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
        CrackedDomain {
            width: 8.0,
            height: 6.0,
            crack: vec![
                [4.0 - c, 3.0 - s],
                [4.0, 3.0],
                [4.0 + c + 0.3 * s, 3.0 + s - 0.3 * c],
            ],
        }
    }

    fn sizing() -> MeshSizing {
        MeshSizing {
            h_tip: 0.05,
            h_crack: 0.2,
            h_far: 1.0,
            grading: 0.3,
            min_angle_deg: 25.0,
        }
    }

    #[test]
    fn areas_sum_to_the_domain_and_elements_are_counter_clockwise() {
        let d = centre_crack(30.0);
        let m = generate(&d, &sizing()).unwrap();
        let total: f64 = (0..m.elements.len()).map(|e| m.triangle(e).area).sum();
        assert!((total - 48.0).abs() < 1e-10 * 48.0, "area {total}");
        assert!((0..m.elements.len()).all(|e| m.triangle(e).area > 0.0));
        // Boundary edges cover the perimeter.
        let perimeter: f64 = m
            .boundary_edges
            .iter()
            .map(|b| {
                let (p, q) = (m.nodes[b.nodes[0]], m.nodes[b.nodes[2]]);
                ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt()
            })
            .sum();
        assert!((perimeter - 28.0).abs() < 1e-10);
        // Every mid-edge node sits at its edge's midpoint.
        for el in &m.elements {
            for (k, [a, b]) in crate::numerics::tri::p2::EDGE_CORNERS.iter().enumerate() {
                let (p, q, r) = (m.nodes[el[*a]], m.nodes[el[*b]], m.nodes[el[3 + k]]);
                assert!((0.5 * (p[0] + q[0]) - r[0]).abs() < 1e-14);
                assert!((0.5 * (p[1] + q[1]) - r[1]).abs() < 1e-14);
            }
        }
    }

    /// A linear field on the corners is, at every node, the same linear
    /// field (a mid-edge node sits at its edge's midpoint); the corners keep
    /// their values.
    #[test]
    fn a_linear_corner_field_is_linear_at_every_node() {
        let m = generate(&centre_crack(30.0), &sizing()).unwrap();
        let f = |p: [f64; 2]| 1.5 * p[0] - 0.25 * p[1] + 3.0;
        let corner: Vec<f64> = m.nodes[..m.corner_count].iter().map(|&p| f(p)).collect();
        let nodal = m.corner_field_at_nodes(&corner);
        assert_eq!(nodal.len(), m.nodes.len());
        assert_eq!(nodal[..m.corner_count], corner[..]);
        for (k, &p) in m.nodes.iter().enumerate() {
            assert!(
                (nodal[k] - f(p)).abs() < 1e-12,
                "node {k}: {} vs {}",
                nodal[k],
                f(p)
            );
        }
    }

    #[test]
    fn crack_segments_are_chains_of_mesh_edges_with_two_faces() {
        let d = centre_crack(30.0);
        let m = generate(&d, &sizing()).unwrap();
        assert_eq!(m.tips.len(), 2);
        for (seg, s) in d.crack.windows(2).enumerate() {
            let len = ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt();
            let edges: Vec<&CrackEdge> =
                m.crack_edges.iter().filter(|e| e.segment == seg).collect();
            let mut covered = 0.0;
            let mut at = s[0];
            for e in &edges {
                let (p, q) = (m.nodes[e.plus[0]], m.nodes[e.plus[2]]);
                // Chained in order, collinear with the segment.
                assert!((p[0] - at[0]).abs() < 1e-12 && (p[1] - at[1]).abs() < 1e-12);
                assert!(segment_distance(q, s[0], s[1]) < 1e-12);
                assert_eq!(m.nodes[e.minus[0]], p);
                assert_eq!(m.nodes[e.minus[2]], q);
                // The two faces have their own mid-edge nodes.
                assert_ne!(e.plus[1], e.minus[1]);
                covered += ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                at = q;
            }
            assert!(
                (covered - len).abs() < 1e-12,
                "segment {seg}: {covered} of {len}"
            );
        }
        // Interior crack vertices are duplicated, the tips are not.
        let first = &m.crack_edges[0];
        assert_eq!(first.plus[0], first.minus[0], "tip shared");
        assert_eq!(first.plus[0], m.tips[0].node);
        for w in m.crack_edges.windows(2) {
            assert_ne!(w[0].plus[2], w[0].minus[2], "crack vertex duplicated");
            assert_eq!(w[0].plus[2], w[1].plus[0]);
            assert_eq!(w[0].minus[2], w[1].minus[0]);
        }
        // The plus element lies to the left of the polyline.
        for e in &m.crack_edges {
            let (p, q) = (m.nodes[e.plus[0]], m.nodes[e.plus[2]]);
            let c = m.triangle(e.plus_element).point([1.0 / 3.0; 3]);
            let cross = (q[0] - p[0]) * (c[1] - p[1]) - (q[1] - p[1]) * (c[0] - p[0]);
            assert!(cross > 0.0);
        }
    }

    #[test]
    fn sizes_are_graded_and_angles_respect_the_limit() {
        let d = centre_crack(45.0);
        let s = sizing();
        let m = generate(&d, &s).unwrap();
        assert!(
            m.min_angle_deg >= s.min_angle_deg - 1e-9,
            "min angle {}",
            m.min_angle_deg
        );
        let tip = m.tips[1].point;
        let mut near_tip = 0.0f64;
        let mut far = 0.0f64;
        for e in 0..m.elements.len() {
            let c = m.triangle(e).point([1.0 / 3.0; 3]);
            let r = ((c[0] - tip[0]).powi(2) + (c[1] - tip[1]).powi(2)).sqrt();
            if r < 0.05 {
                near_tip = near_tip.max(m.element_size(e));
            }
            far = far.max(m.element_size(e));
        }
        // The area bound allows edges up to about twice h for the angle limit.
        assert!(
            near_tip > 0.0 && near_tip < 2.0 * (s.h_tip + s.grading * 0.05),
            "{near_tip}"
        );
        assert!(far > 5.0 * near_tip, "graded: far {far}, tip {near_tip}");
    }

    #[test]
    fn same_input_same_mesh() {
        let d = centre_crack(60.0);
        let a = generate(&d, &sizing()).unwrap();
        let b = generate(&d, &sizing()).unwrap();
        assert_eq!(a, b);
        // An uncracked rectangle and an edge crack also mesh.
        let plain = CrackedDomain {
            width: 2.0,
            height: 1.0,
            crack: Vec::new(),
        };
        let m = generate(&plain, &sizing()).unwrap();
        assert!(m.crack_edges.is_empty() && m.tips.is_empty());
        let edge = CrackedDomain {
            width: 2.0,
            height: 1.0,
            crack: vec![[0.0, 0.5], [0.6, 0.5]],
        };
        let m = generate(&edge, &sizing()).unwrap();
        assert_eq!(m.tips.len(), 1);
        let mouth = m.crack_edges[0];
        assert_ne!(mouth.plus[0], mouth.minus[0], "the mouth has two nodes");
    }

    /// An edge notch from the bottom edge, kinked once: the mesh covers the
    /// rectangle, every crack vertex but the tip is duplicated up to the
    /// boundary (the mouth included), the two mouth copies each close one
    /// side's boundary edge, the faces are chains of constraint edges, and
    /// the same input gives the same mesh.
    #[test]
    fn an_edge_notch_is_cut_up_to_the_boundary() {
        let d = CrackedDomain {
            width: 4.0,
            height: 3.0,
            crack: vec![[1.5, 0.0], [1.7, 0.8], [2.2, 1.3]],
        };
        assert_eq!(d.tip_vertices(), [2]);
        let m = generate(&d, &sizing()).unwrap();
        assert_eq!(m, generate(&d, &sizing()).unwrap(), "deterministic");
        let total: f64 = (0..m.elements.len()).map(|e| m.triangle(e).area).sum();
        assert!((total - 12.0).abs() < 1e-10 * 12.0, "area {total}");
        assert_eq!(m.tips.len(), 1);
        assert_eq!(m.tips[0].point, [2.2, 1.3]);
        let (first, last) = (m.crack_edges[0], m.crack_edges[m.crack_edges.len() - 1]);
        assert_eq!(m.nodes[first.plus[0]], [1.5, 0.0]);
        assert_ne!(first.plus[0], first.minus[0], "the mouth has two nodes");
        assert_eq!(last.plus[2], last.minus[2], "the tip has one");
        assert_eq!(last.plus[2], m.tips[0].node);
        for w in m.crack_edges.windows(2) {
            assert_ne!(w[0].plus[2], w[0].minus[2], "face nodes duplicated");
            assert_eq!(w[0].plus[2], w[1].plus[0]);
            assert_eq!(w[0].minus[2], w[1].minus[0]);
        }
        // The bottom edge's boundary edges at the mouth: one ends at one copy,
        // the next starts at the other; the perimeter is covered once.
        let touching = |n: usize| -> Vec<&BoundaryEdge> {
            m.boundary_edges
                .iter()
                .filter(|b| b.nodes[0] == n || b.nodes[2] == n)
                .collect()
        };
        let (plus, minus) = (touching(first.plus[0]), touching(first.minus[0]));
        assert_eq!(
            (plus.len(), minus.len()),
            (1, 1),
            "one boundary edge per copy"
        );
        let at_mouth = [plus[0], minus[0]];
        assert!(at_mouth.iter().all(|b| b.side == Side::Bottom));
        let perimeter: f64 = m
            .boundary_edges
            .iter()
            .map(|b| {
                let (p, q) = (m.nodes[b.nodes[0]], m.nodes[b.nodes[2]]);
                ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt()
            })
            .sum();
        assert!((perimeter - 14.0).abs() < 1e-10);
        // The segments are chains of mesh edges covering their length.
        for (seg, s) in d.crack.windows(2).enumerate() {
            let len = ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt();
            let covered: f64 = m
                .crack_edges
                .iter()
                .filter(|e| e.segment == seg)
                .map(|e| {
                    let (p, q) = (m.nodes[e.plus[0]], m.nodes[e.plus[2]]);
                    ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt()
                })
                .sum();
            assert!((covered - len).abs() < 1e-12, "segment {seg}");
        }
        // A crack inside has two tips, a crack from edge to edge none.
        assert_eq!(centre_crack(30.0).tip_vertices(), [0, 3 - 1]);
        let through = CrackedDomain {
            width: 2.0,
            height: 1.0,
            crack: vec![[0.0, 0.5], [2.0, 0.5]],
        };
        assert!(through.tip_vertices().is_empty());
    }

    /// The fixed subdivision: the stations of each segment are graded from
    /// both ends (spacing ≤ h(s), the first at about h_tip), become mesh
    /// nodes with both faces' copies, the crack edges are exactly the
    /// station-to-station links, and the refinement still meets the angle
    /// limit and the size field elsewhere.
    #[test]
    fn a_fixed_subdivision_is_kept() {
        let d = centre_crack(30.0);
        let s = sizing();
        let stations: Vec<Vec<[f64; 2]>> = d
            .crack
            .windows(2)
            .map(|w| subdivide_segment(w[0], w[1], &s))
            .collect();
        for (w, st) in d.crack.windows(2).zip(&stations) {
            let mut chain = vec![w[0]];
            chain.extend(st);
            chain.push(w[1]);
            let len =
                |p: [f64; 2], q: [f64; 2]| ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
            let total = len(w[0], w[1]);
            let mut at = 0.0;
            for link in chain.windows(2) {
                let h = len(link[0], link[1]);
                let mid = at + 0.5 * h;
                let allowed = (s.h_tip + s.grading * mid.min(total - mid)).min(s.h_crack);
                assert!(
                    h <= allowed * (1.0 + 1e-9) + 0.5 * s.grading * h,
                    "{h} vs {allowed}"
                );
                at += h;
            }
            assert!(
                len(chain[0], chain[1]) < 1.2 * s.h_tip,
                "graded from the ends"
            );
        }
        let m = generate_subdivided(&d, &stations, &[], &s).unwrap();
        assert_eq!(m, generate_subdivided(&d, &stations, &[], &s).unwrap());
        let links: usize = stations.iter().map(|st| st.len() + 1).sum();
        assert_eq!(m.crack_edges.len(), links, "no crack edge split");
        for (seg, st) in stations.iter().enumerate() {
            let ends: Vec<[f64; 2]> = m
                .crack_edges
                .iter()
                .filter(|e| e.segment == seg)
                .skip(1)
                .map(|e| m.nodes[e.plus[0]])
                .collect();
            assert_eq!(&ends, st, "segment {seg}: stations in order");
        }
        let total: f64 = (0..m.elements.len()).map(|e| m.triangle(e).area).sum();
        assert!((total - 48.0).abs() < 1e-10 * 48.0, "area {total}");
        // Away from the crack the angle limit holds; a triangle on it may
        // fall below (spade's keep_constraint_edges cannot split a crack
        // edge its circumcentre encroaches).
        let on_crack = |e: usize| {
            m.elements[e][..3].iter().any(|&n| {
                d.crack
                    .windows(2)
                    .any(|w| segment_distance(m.nodes[n], w[0], w[1]) < 1e-12)
            })
        };
        let (mut near, mut away) = (f64::INFINITY, f64::INFINITY);
        for e in 0..m.elements.len() {
            let a = min_interior_angle(&m.triangle(e));
            if on_crack(e) {
                near = near.min(a);
            } else {
                away = away.min(a);
            }
        }
        eprintln!("min angle: on the crack {near}, away {away}");
        assert!(away >= s.min_angle_deg - 1e-9, "away from the crack {away}");
        assert!(near >= 20.0, "on the crack {near}");
        assert!(matches!(
            generate_subdivided(&d, &stations[..1], &[], &s),
            Err(MeshError::Stations {
                segments: 2,
                given: 1
            })
        ));
    }

    #[test]
    fn bad_input_is_refused() {
        let mut d = centre_crack(30.0);
        d.crack.push([9.0, 3.0]);
        assert!(matches!(
            generate(&d, &sizing()),
            Err(MeshError::Outside { index: 3, .. })
        ));
        let mut s = sizing();
        s.h_tip = 0.0;
        assert!(matches!(
            generate(&centre_crack(30.0), &s),
            Err(MeshError::BadSize { .. })
        ));
    }
}
