//! [`remesh`]: the mesh of a crack after an advance, rebuilt locally around
//! the new segments where possible (issue 23: "remesh locally around the
//! tip where possible, globally otherwise").
//!
//! The local remesh of an old mesh for a polyline that grew by new segments
//! (each new segment with its fixed stations, [`super::mesh::subdivide_segment`]):
//! 1. the patch: the old elements within `radius` of a new crack link, or
//!    too large for the new size field, closed so that (a) a crack edge has
//!    both its faces in the patch or none, (b) a patch boundary vertex
//!    carries exactly two patch boundary edges (no pinch; the domain's
//!    boundary edges of patch elements count), (c) the patch has no hole
//!    (every element outside it is connected to the domain's boundary
//!    outside it); the patch boundary is then one or more simple loops (one
//!    per advanced tip) that avoid the crack except where the crack enters
//!    them. A loop may run along the domain's boundary (through a crack's
//!    mouth too): the old boundary edges of patch elements are loop edges,
//!    each split into n = ⌈ℓ/h⌉ equal pieces where the new size field h
//!    (its smallest value at the edge's ends and midpoint) is finer than
//!    the edge's length ℓ, and the old boundary vertices are never removed:
//!    the outer boundary keeps its old vertices and refines its old edges
//!    only inside the patch, as the global remesh refines the old boundary
//!    subdivision (the transfer's P2 boundary traces are then carried over
//!    exactly, to round-off where an edge was split). Without the split, a
//!    constraint edge coarser than the new size field beside it leaves thin
//!    triangles (measured: 14.4° against the 20° floor, the `Quality`
//!    fallback, for a tip advanced to 0.1 from an edge; `local::tests`);
//! 2. the patch is meshed alone (a constrained Delaunay triangulation of
//!    its loop vertices and the crack's points inside it, the loops (with
//!    the boundary pieces of step 1) and the crack links inside as
//!    constraints, Ruppert refinement that keeps the constraint edges, then
//!    the same size loop as [`super::mesh::generate`] on the faces inside
//!    the loops): the loop edges between the patch and kept elements are not
//!    split, so the patch's edges (and their P2 mid-side nodes) there are the
//!    old ones. The size loop asks a face on a loop piece for no less than
//!    the piece's own size (the size h = max(h_new, ℓ) for a piece of
//!    length ℓ): a kept edge coarser than the new size field beside it
//!    (kept elements graded for the old tip, up to about 1.8 h_new on the
//!    built-ins) otherwise got a centroid close to it, a flat triangle whose
//!    circumcentre encroaches the piece (so the refinement does not insert
//!    it) or lies beyond it among kept elements (and was inserted there,
//!    changing them): the `Quality` and `Changed` fallbacks of the KGD and
//!    saturated built-ins;
//! 3. the whole mesh is the constrained Delaunay triangulation of the kept
//!    old vertices (old order) and the patch's new vertices (patch order),
//!    every kept element's edges, the loops and all crack links as
//!    constraints (so the kept elements are reproduced exactly: steps 2 and
//!    3 are one triangulation, and a circumcentre the refinement would put
//!    into a kept element encroaches one of its constrained edges and is
//!    not inserted), numbered as a global mesh (the P2 numbering of
//!    [`super::mesh`]).
//!
//! It falls back to the global remesh ([`super::mesh::generate_subdivided`])
//! and says why ([`Fallback`]) when there is no old mesh or nothing new, a
//! new crack point lies on the domain's boundary (a tip reaching it would
//! add a boundary vertex) or the outer boundary's vertices are not the old
//! ones and the pieces of step 1, the
//! patch's boundary is not simple after the closure, a new crack link
//! cannot be constrained, a kept element is not reproduced, or a new
//! element's smallest angle is below the global mesher's floor
//! min(min_angle_deg, [`CRACK_FLOOR_DEG`]) (the global mesh meets
//! min_angle_deg away from the crack and 20° on it, where
//! `keep_constraint_edges` cannot split a crack edge; the patch cannot split
//! its loop edges either, so the floor applies to all its elements), after
//! `ATTEMPTS` attempts (an attempt that changed a kept element, or made a
//! bad element at the loop, grows the patch there and tries again; a bad
//! element at an old vertex the removal rule kept inside the patch removes
//! that vertex in the next attempt).
//!
//! Deterministic: no hash-map iteration order enters the result (maps are
//! only looked up); nodes and elements follow the triangulation's indices.

use std::collections::HashMap;

use spade::{AngleLimit, Point2, RefinementParameters, Triangulation};

use super::mesh::{
    CrackedDomain, MAX_VERTICES, MeshError, MeshSizing, TriMesh, area_of_size, check_positive,
    generate_subdivided, min_interior_angle, number_p2, segment_distance,
};

/// The patch radius of a crack-path remesh per Δs: the elements within
/// 2 Δs of the new segment (the new tip's graded zone; the size loop adds
/// any element the new size field finds too large).
pub const PATCH_RADIUS_PER_DS: f64 = 2.0;

/// An old element whose area exceeds this many times the new size field's
/// area bound joins the patch (the longer crack lowers the size field along
/// its band by at most grading·Δs; the global mesher itself leaves
/// triangles between its angle limit and its area bound).
const TOO_LARGE: f64 = 2.0;

/// The smallest angle the global mesher reaches on the crack (its test
/// `a_fixed_subdivision_is_kept`: `keep_constraint_edges` cannot split a
/// crack edge that a circumcentre encroaches), the patch's floor there.
pub const CRACK_FLOOR_DEG: f64 = 20.0;

/// How the mesh is rebuilt after an advance (`crack_path.mesh.remesh`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemeshMode {
    /// A patch around the new segments, the rest kept; global when that fails.
    Local,
    /// The whole domain.
    Global,
}

/// Why a local remesh fell back to the global one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fallback {
    /// No mesh to keep (the first mesh).
    NoPrevious,
    /// The polyline has no new point.
    NothingNew,
    /// A new crack point on the domain's boundary, or the outer boundary's vertices not the old ones and the split points.
    Boundary,
    /// The patch boundary is not simple loops after the closure.
    NotSimple,
    /// A new crack link crosses a kept edge, or a new point lies outside the patch.
    Crossing,
    /// The patch could not be meshed (the refinement's budget or an insertion).
    Meshing,
    /// A kept element was not reproduced.
    Changed,
    /// The patch's smallest angle (degrees) is below the quality floor.
    Quality(f64),
    /// The caller refused the local mesh (the crack-path model: a new tip's
    /// ring not resolved, `crack_path::tip::ring_resolution`).
    Refused,
}

/// What [`remesh`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RemeshKind {
    /// The global remesh was asked for.
    Global,
    /// A local remesh: patch elements of the old mesh replaced, elements kept.
    Local {
        /// Old elements in the patch.
        patch: usize,
        /// Old elements kept.
        kept: usize,
        /// New elements in the patch.
        new: usize,
        /// Smallest angle of the new patch elements (degrees).
        min_angle_deg: f64,
    },
    /// A local remesh was asked for and the global one made instead.
    Fallback(Fallback),
}

impl RemeshKind {
    /// A short name for traces: "global", "local" or `"fallback:<reason>"`.
    pub fn label(&self) -> String {
        match self {
            RemeshKind::Global => "global".into(),
            RemeshKind::Local { .. } => "local".into(),
            RemeshKind::Fallback(f) => format!("fallback:{f:?}"),
        }
    }
}

/// A new mesh and how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct Remeshed {
    /// The mesh.
    pub mesh: TriMesh,
    /// Local, global or a fallback.
    pub kind: RemeshKind,
    /// For each new element: the old element it reproduces (local remesh only).
    pub kept: Vec<Option<usize>>,
}

/// The mesh of `domain` with the crack's fixed `stations` (as
/// [`generate_subdivided`]), rebuilt from `old` locally (module docs) when
/// `mode` is [`RemeshMode::Local`] and `old` is given, otherwise (or on a
/// fallback) globally with the fixed `boundary` points.
pub fn remesh(
    old: Option<&TriMesh>,
    domain: &CrackedDomain,
    stations: &[Vec<[f64; 2]>],
    boundary: &[[f64; 2]],
    sizing: &MeshSizing,
    mode: RemeshMode,
    radius: f64,
) -> Result<Remeshed, MeshError> {
    let global = |kind: RemeshKind| -> Result<Remeshed, MeshError> {
        let mesh = generate_subdivided(domain, stations, boundary, sizing)?;
        Ok(Remeshed {
            kept: vec![None; mesh.elements.len()],
            mesh,
            kind,
        })
    };
    if mode == RemeshMode::Global {
        return global(RemeshKind::Global);
    }
    let Some(old) = old else {
        return global(RemeshKind::Fallback(Fallback::NoPrevious));
    };
    check_positive("radius", radius)?;
    let segments = domain.crack.len().saturating_sub(1);
    if stations.len() != segments {
        return Err(MeshError::Stations {
            segments,
            given: stations.len(),
        });
    }
    match local(old, domain, stations, sizing, radius, &[]) {
        Ok(r) => Ok(r),
        Err(Failure::Fallback(f)) => global(RemeshKind::Fallback(f)),
        Err(Failure::Mesh(e)) => Err(e),
    }
}

/// A local remesh of `old` for the same crack (no advance) around
/// `centres` (e.g. the tips): the patch of radius `radius` about them,
/// its old vertices within radius/2 of a centre removed and the patch
/// refined again (module docs); `kind` says whether it was local or fell
/// back to the global remesh. The no-advance remesh of verification 5.
pub fn remesh_around(
    old: &TriMesh,
    domain: &CrackedDomain,
    stations: &[Vec<[f64; 2]>],
    sizing: &MeshSizing,
    centres: &[[f64; 2]],
    radius: f64,
) -> Result<Remeshed, MeshError> {
    check_positive("radius", radius)?;
    match local(old, domain, stations, sizing, radius, centres) {
        Ok(r) => Ok(r),
        Err(Failure::Fallback(f)) => {
            let mesh = generate_subdivided(domain, stations, &old.boundary_vertices(), sizing)?;
            Ok(Remeshed {
                kept: vec![None; mesh.elements.len()],
                mesh,
                kind: RemeshKind::Fallback(f),
            })
        }
        Err(Failure::Mesh(e)) => Err(e),
    }
}

/// A local remesh that did not succeed.
enum Failure {
    Fallback(Fallback),
    Mesh(MeshError),
}

impl From<Fallback> for Failure {
    fn from(f: Fallback) -> Self {
        Failure::Fallback(f)
    }
}

/// A position's bits, the key of a geometric vertex.
fn key(p: [f64; 2]) -> [u64; 2] {
    [p[0].to_bits(), p[1].to_bits()]
}

/// An element's corner keys, sorted: the key of a triangle.
fn triangle_key(mesh: &TriMesh, el: &[usize; 6]) -> [[u64; 2]; 3] {
    let mut k = [0, 1, 2].map(|i| key(mesh.nodes[el[i]]));
    k.sort();
    k
}

/// For each new element: the old element with the same corners, if any.
pub fn same_elements(old: &TriMesh, new: &TriMesh) -> Vec<Option<usize>> {
    let by_corners: HashMap<[[u64; 2]; 3], usize> = old
        .elements
        .iter()
        .enumerate()
        .map(|(e, el)| (triangle_key(old, el), e))
        .collect();
    new.elements
        .iter()
        .map(|el| by_corners.get(&triangle_key(new, el)).copied())
        .collect()
}

/// The crack's points per segment: its start, its stations, its end.
fn chains(domain: &CrackedDomain, stations: &[Vec<[f64; 2]>]) -> Vec<Vec<[f64; 2]>> {
    domain
        .crack
        .windows(2)
        .zip(stations)
        .map(|(w, st)| {
            let mut c = vec![w[0]];
            c.extend(st);
            c.push(w[1]);
            c
        })
        .collect()
}

/// Even–odd point-in-polygon over all loop edges.
fn inside(p: [f64; 2], edges: &[([f64; 2], [f64; 2])]) -> bool {
    let mut odd = false;
    for &(a, b) in edges {
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                odd = !odd;
            }
        }
    }
    odd
}

/// Attempts of a local remesh: a kept element the refinement changed, or
/// the old elements at the loop vertices of a new element below the angle
/// floor, join the patch (the old vertices the removal rule kept at such an
/// element leave it), and the patch is remeshed again.
const ATTEMPTS: usize = 6;

/// The local remesh (module docs, steps 1–3), retried with a grown patch
/// when the refinement changed a kept element.
fn local(
    old: &TriMesh,
    domain: &CrackedDomain,
    stations: &[Vec<[f64; 2]>],
    sizing: &MeshSizing,
    radius: f64,
    centres: &[[f64; 2]],
) -> Result<Remeshed, Failure> {
    let mut forced = Forced {
        elements: vec![false; old.elements.len()],
        removed: vec![false; old.corner_count],
    };
    let mut last = Fallback::Changed;
    for _ in 0..ATTEMPTS {
        match local_once(old, domain, stations, sizing, radius, centres, &forced) {
            Err(Attempt::Lost(retry, why)) => {
                last = why;
                for e in retry.elements {
                    forced.elements[e] = true;
                }
                for v in retry.removed {
                    forced.removed[v] = true;
                }
            }
            Err(Attempt::Failed(f)) => return Err(f),
            Ok(r) => return Ok(r),
        }
    }
    Err(last.into())
}

/// What the attempts so far put into the next one: old elements forced
/// into the patch, old vertices inside it forced out.
struct Forced {
    elements: Vec<bool>,
    removed: Vec<bool>,
}

/// What a failed attempt puts into the next one.
struct Retry {
    /// Old elements that join the patch.
    elements: Vec<usize>,
    /// Old vertices inside the patch that are removed.
    removed: Vec<usize>,
}

/// A failed attempt: what to change for a retry, or a failure.
enum Attempt {
    Lost(Retry, Fallback),
    Failed(Failure),
}

impl From<Failure> for Attempt {
    fn from(f: Failure) -> Self {
        Attempt::Failed(f)
    }
}

impl From<Fallback> for Attempt {
    fn from(f: Fallback) -> Self {
        Attempt::Failed(Failure::Fallback(f))
    }
}

/// One attempt of [`local`] with the elements and vertices `forced` in
/// and out of the patch.
fn local_once(
    old: &TriMesh,
    domain: &CrackedDomain,
    stations: &[Vec<[f64; 2]>],
    sizing: &MeshSizing,
    radius: f64,
    centres: &[[f64; 2]],
    forced: &Forced,
) -> Result<Remeshed, Attempt> {
    let scale = domain.width.max(domain.height);
    let tol = 1e-12 * scale;
    // Geometric vertices of the old mesh: the first corner node at a position.
    let mut vertex_at: HashMap<[u64; 2], usize> = HashMap::new();
    let geo: Vec<usize> = (0..old.corner_count)
        .map(|n| *vertex_at.entry(key(old.nodes[n])).or_insert(n))
        .collect();
    let corners = |e: usize| [0, 1, 2].map(|k| geo[old.elements[e][k]]);
    // Geometric edges → their elements (one on the boundary, two inside,
    // the two faces' elements on a crack edge).
    let mut edge_elements: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    let mut vertex_elements: Vec<Vec<usize>> = vec![Vec::new(); old.corner_count];
    let edge_key = |a: usize, b: usize| if a < b { (a, b) } else { (b, a) };
    for e in 0..old.elements.len() {
        let c = corners(e);
        for k in 0..3 {
            edge_elements
                .entry(edge_key(c[k], c[(k + 1) % 3]))
                .or_default()
                .push(e);
            vertex_elements[c[k]].push(e);
        }
    }
    let neighbours = |e: usize| -> Vec<usize> {
        let c = corners(e);
        (0..3)
            .flat_map(|k| {
                edge_elements[&edge_key(c[k], c[(k + 1) % 3])]
                    .iter()
                    .copied()
            })
            .filter(|&f| f != e)
            .collect()
    };
    // New crack points and links.
    let chains = chains(domain, stations);
    let is_new = |p: [f64; 2]| !vertex_at.contains_key(&key(p));
    let new_links: Vec<([f64; 2], [f64; 2])> = chains
        .iter()
        .flat_map(|c| c.windows(2).map(|w| (w[0], w[1])))
        .filter(|&(p, q)| is_new(p) || is_new(q))
        .collect();
    if new_links.is_empty() && centres.is_empty() {
        return Err(Fallback::NothingNew.into());
    }
    let dist = |p: [f64; 2]| {
        new_links
            .iter()
            .map(|&(a, b)| segment_distance(p, a, b))
            .chain(
                centres
                    .iter()
                    .map(|c| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt()),
            )
            .fold(f64::INFINITY, f64::min)
    };
    // Step 1: the seed patch.
    let tips = domain.tip_ends(tol);
    let near = |p: [f64; 2]| dist(p) < radius;
    let mut in_patch: Vec<bool> = (0..old.elements.len())
        .map(|e| {
            let t = old.triangle(e);
            let c = t.point([1.0 / 3.0; 3]);
            let (d_tip, d_crack) = domain.distances(c, &tips);
            forced.elements[e]
                || t.corners.iter().any(|&p| near(p))
                || near(c)
                || t.area > TOO_LARGE * area_of_size(sizing.size(d_tip, d_crack))
        })
        .collect();
    // The closure (a)–(c).
    let mut closed = false;
    for _ in 0..50 {
        let mut changed = false;
        for ce in &old.crack_edges {
            let (p, m) = (ce.plus_element, ce.minus_element);
            if in_patch[p] != in_patch[m] {
                in_patch[p] = true;
                in_patch[m] = true;
                changed = true;
            }
        }
        let mut degree = vec![0usize; old.corner_count];
        for e in 0..old.elements.len() {
            if !in_patch[e] {
                continue;
            }
            let c = corners(e);
            for k in 0..3 {
                // A patch boundary edge: one of its elements in the patch (an
                // edge on the domain's boundary has only that one).
                let els = &edge_elements[&edge_key(c[k], c[(k + 1) % 3])];
                if els.iter().filter(|&&f| in_patch[f]).count() == 1 {
                    degree[c[k]] += 1;
                    degree[c[(k + 1) % 3]] += 1;
                }
            }
        }
        for v in 0..old.corner_count {
            if degree[v] > 2 {
                for &e in &vertex_elements[v] {
                    if !in_patch[e] {
                        in_patch[e] = true;
                        changed = true;
                    }
                }
            }
        }
        // Holes: the elements outside the patch not reached from the boundary.
        let mut reached = vec![false; old.elements.len()];
        let mut todo: Vec<usize> = (0..old.elements.len())
            .filter(|&e| {
                let c = corners(e);
                !in_patch[e]
                    && (0..3).any(|k| edge_elements[&edge_key(c[k], c[(k + 1) % 3])].len() == 1)
            })
            .collect();
        for &e in &todo {
            reached[e] = true;
        }
        while let Some(e) = todo.pop() {
            for f in neighbours(e) {
                if !in_patch[f] && !reached[f] {
                    reached[f] = true;
                    todo.push(f);
                }
            }
        }
        for e in 0..old.elements.len() {
            if !in_patch[e] && !reached[e] {
                in_patch[e] = true;
                changed = true;
            }
        }
        if !changed {
            closed = true;
            break;
        }
    }
    if !closed {
        return Err(Fallback::NotSimple.into());
    }
    let patch: Vec<usize> = (0..old.elements.len()).filter(|&e| in_patch[e]).collect();
    // A new crack point on the domain's boundary (a tip reaching it) would
    // add a boundary vertex: the boundary is kept exactly, so that is global.
    if chains
        .iter()
        .flatten()
        .any(|&p| is_new(p) && domain.on_boundary(p, tol))
    {
        return Err(Fallback::Boundary.into());
    }
    // The loops: patch boundary edges oriented with the patch on their left.
    let mut next: Vec<usize> = vec![usize::MAX; old.corner_count];
    let mut loop_vertices: Vec<usize> = Vec::new();
    for &e in &patch {
        let c = corners(e);
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            let els = &edge_elements[&edge_key(a, b)];
            if els.iter().filter(|&&f| in_patch[f]).count() == 1 {
                if next[a] != usize::MAX {
                    return Err(Fallback::NotSimple.into());
                }
                next[a] = b;
                loop_vertices.push(a);
            }
        }
    }
    loop_vertices.sort_unstable();
    let loop_edges: Vec<(usize, usize)> = loop_vertices.iter().map(|&a| (a, next[a])).collect();
    if loop_edges.iter().any(|&(_, b)| next[b] == usize::MAX) {
        return Err(Fallback::NotSimple.into());
    }
    let loop_segments: Vec<([f64; 2], [f64; 2])> = loop_edges
        .iter()
        .map(|&(a, b)| (old.nodes[a], old.nodes[b]))
        .collect();
    let on_loop: Vec<bool> = {
        let mut f = vec![false; old.corner_count];
        for &v in &loop_vertices {
            f[v] = true;
        }
        f
    };
    // Old vertices inside the patch (not on a kept element).
    let interior: Vec<bool> = (0..old.corner_count)
        .map(|v| !vertex_elements[v].is_empty() && vertex_elements[v].iter().all(|&e| in_patch[e]))
        .collect();
    // The old vertices inside the patch that the new crack would crowd
    // (closer to a new link than their largest element), and those an
    // earlier attempt found at a bad element, are removed; the others
    // stay, so the patch keeps the old triangulation away from the new
    // segment and its loop edges keep their old neighbours.
    let removed: Vec<bool> = (0..old.corner_count)
        .map(|v| {
            interior[v]
                && geo[v] == v
                && !domain.on_boundary(old.nodes[v], tol)
                && (forced.removed[v] || {
                    let p = old.nodes[v];
                    let size = vertex_elements[v]
                        .iter()
                        .map(|&e| old.element_size(e))
                        .fold(0.0, f64::max);
                    dist(p)
                        < size.max(if centres.is_empty() {
                            0.0
                        } else {
                            0.5 * radius
                        })
                })
        })
        .collect();
    if chains
        .iter()
        .flatten()
        .any(|&p| is_new(p) && !inside(p, &loop_segments))
    {
        return Err(Fallback::Crossing.into());
    }
    // Step 2: the triangulation of the kept and retained old vertices (old
    // order), the crack's points, the crack links and the loops as
    // constraints; the refinement's size loop acts inside the loops only.
    let mesh_err = |e: MeshError| Attempt::Failed(Failure::Mesh(e));
    let ins = |cdt: &mut super::mesh::Cdt, p: [f64; 2]| {
        cdt.insert(Point2::new(p[0], p[1]))
            .map_err(|e| MeshError::Insertion(format!("{e:?}")))
    };
    let mut cdt = super::mesh::Cdt::new();
    let mut handle = HashMap::new();
    for v in 0..old.corner_count {
        if geo[v] == v && !removed[v] {
            handle.insert(
                key(old.nodes[v]),
                ins(&mut cdt, old.nodes[v]).map_err(mesh_err)?,
            );
        }
    }
    for &p in chains.iter().flatten() {
        let h = ins(&mut cdt, p).map_err(mesh_err)?;
        handle.insert(key(p), h);
    }
    // The loop edges on the domain's boundary (one old element each) are
    // split where the new size field is finer than the old edge: n equal
    // pieces, n = ⌈ℓ / h⌉ with h the smallest size at the edge's ends and
    // midpoint, the old vertices kept (the new boundary subdivision refines
    // the old one, as the global remesh's boundary does). A long constraint
    // edge beside a finer size field would otherwise leave thin triangles
    // (the quality fallbacks beside a coarse boundary edge). The other loop
    // edges border kept elements and stay whole.
    let mut split_points: Vec<[f64; 2]> = Vec::new();
    let mut loop_chains: Vec<Vec<[f64; 2]>> = Vec::with_capacity(loop_edges.len());
    for (&(a, b), &(pa, pb)) in loop_edges.iter().zip(&loop_segments) {
        let at = |t: f64| [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])];
        let n = if edge_elements[&edge_key(a, b)].len() == 1 {
            let len = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
            let h = [0.0, 0.5, 1.0]
                .map(|t| {
                    let (d_tip, d_crack) = domain.distances(at(t), &tips);
                    sizing.size(d_tip, d_crack)
                })
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            ((len / h) * (1.0 - 1e-9)).ceil().max(1.0) as usize
        } else {
            1
        };
        let mut chain = vec![pa];
        for k in 1..n {
            let p = at(k as f64 / n as f64);
            handle.insert(key(p), ins(&mut cdt, p).map_err(mesh_err)?);
            split_points.push(p);
            chain.push(p);
        }
        chain.push(pb);
        loop_chains.push(chain);
    }
    let constrain = |cdt: &mut super::mesh::Cdt, p: [f64; 2], q: [f64; 2]| -> Result<(), Attempt> {
        let (Some(&a), Some(&b)) = (handle.get(&key(p)), handle.get(&key(q))) else {
            return Err(Fallback::Crossing.into());
        };
        if a == b || !cdt.can_add_constraint(a, b) {
            return Err(Fallback::Crossing.into());
        }
        cdt.add_constraint(a, b);
        Ok(())
    };
    for c in &chains {
        for w in c.windows(2) {
            constrain(&mut cdt, w[0], w[1])?;
        }
    }
    for chain in &loop_chains {
        for w in chain.windows(2) {
            constrain(&mut cdt, w[0], w[1])?;
        }
    }
    // Every kept element's edges are constraints too: a circumcentre the
    // refinement would put into a kept element encroaches one of its edges
    // (seen from inside a triangle one edge subtends more than 90°) and is
    // not inserted, so the refinement acts inside the loops only. Without
    // them the circumcentre of a flat patch triangle on a loop edge could
    // land beyond the loop among kept elements and change them (the
    // `Changed` attempts of the built-ins). An edge that cannot be
    // constrained is left to the check below.
    let mut kept_edges: Vec<(usize, usize)> = (0..old.elements.len())
        .filter(|&e| !in_patch[e])
        .flat_map(|e| {
            let c = corners(e);
            (0..3).map(move |k| edge_key(c[k], c[(k + 1) % 3]))
        })
        .collect();
    kept_edges.sort_unstable();
    kept_edges.dedup();
    for (a, b) in kept_edges {
        let (Some(&ha), Some(&hb)) = (
            handle.get(&key(old.nodes[a])),
            handle.get(&key(old.nodes[b])),
        ) else {
            continue;
        };
        if ha != hb && cdt.can_add_constraint(ha, hb) {
            cdt.add_constraint(ha, hb);
        }
    }
    // The loop pieces: a face on one is not asked to be smaller than the
    // piece (a kept edge coarser than the new size field beside it would
    // otherwise get a centroid close to it, a flat triangle whose
    // circumcentre encroaches the piece, which stays whole).
    let piece = |p: [f64; 2], q: [f64; 2]| {
        let (a, b) = (key(p), key(q));
        if a < b { (a, b) } else { (b, a) }
    };
    let mut loop_pieces: Vec<([u64; 2], [u64; 2])> = loop_chains
        .iter()
        .flat_map(|c| c.windows(2).map(|w| piece(w[0], w[1])))
        .collect();
    loop_pieces.sort_unstable();
    loop {
        let params = RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(sizing.min_angle_deg))
            .with_max_allowed_area(area_of_size(sizing.h_far))
            .with_max_additional_vertices(MAX_VERTICES.saturating_sub(cdt.num_vertices()))
            .keep_constraint_edges();
        if !cdt.refine(params).refinement_complete {
            return Err(Fallback::Meshing.into());
        }
        let too_large: Vec<Point2<f64>> = cdt
            .inner_faces()
            .filter_map(|f| {
                let c = f.center();
                if !inside([c.x, c.y], &loop_segments) {
                    return None;
                }
                let (d_tip, d_crack) = domain.distances([c.x, c.y], &tips);
                let on_loop = f
                    .adjacent_edges()
                    .into_iter()
                    .filter(|e| e.is_constraint_edge())
                    .map(|e| {
                        let [p, q] = e.positions().map(|v| [v.x, v.y]);
                        if loop_pieces.binary_search(&piece(p, q)).is_ok() {
                            (q[0] - p[0]).hypot(q[1] - p[1])
                        } else {
                            0.0
                        }
                    })
                    .fold(0.0, f64::max);
                let h = sizing.size(d_tip, d_crack).max(on_loop);
                (f.area() > area_of_size(h)).then_some(c)
            })
            .collect();
        if too_large.is_empty() {
            break;
        }
        if cdt.num_vertices() + too_large.len() > MAX_VERTICES {
            return Err(Fallback::Meshing.into());
        }
        for c in too_large {
            ins(&mut cdt, [c.x, c.y]).map_err(mesh_err)?;
        }
    }
    let mesh = number_p2(&cdt, domain, &tips, tol);
    // Check: the kept elements reproduced, the patch's quality.
    let kept = same_elements(old, &mesh);
    let n_kept = old.elements.len() - patch.len();
    let kept_ok = kept
        .iter()
        .filter(|k| k.is_some_and(|o| !in_patch[o]))
        .count();
    if kept_ok != n_kept {
        // The lost elements and their neighbours join the patch.
        let mut found = vec![false; old.elements.len()];
        for o in kept.iter().flatten() {
            found[*o] = true;
        }
        let lost: Vec<usize> = (0..old.elements.len())
            .filter(|&e| !in_patch[e] && !found[e])
            .flat_map(|e| {
                corners(e)
                    .into_iter()
                    .flat_map(|v| vertex_elements[v].iter().copied())
                    .collect::<Vec<_>>()
            })
            .collect();
        return Err(Attempt::Lost(
            Retry {
                elements: lost,
                removed: Vec::new(),
            },
            Fallback::Changed,
        ));
    }
    let kept: Vec<Option<usize>> = kept
        .into_iter()
        .map(|k| k.filter(|&o| !in_patch[o]))
        .collect();
    // The outer boundary: the old vertices and the split points exactly (its
    // edges in the patch are loop constraints, those of kept elements are kept).
    let boundary_keys = |m: &TriMesh| {
        let mut k: Vec<[u64; 2]> = m.boundary_vertices().into_iter().map(key).collect();
        k.sort_unstable();
        k
    };
    let mut expected = boundary_keys(old);
    expected.extend(split_points.iter().map(|&p| key(p)));
    expected.sort_unstable();
    if boundary_keys(&mesh) != expected {
        return Err(Fallback::Boundary.into());
    }
    // The global mesher's floor (its smallest angles are on the crack).
    let floor = sizing.min_angle_deg.min(CRACK_FLOOR_DEG);
    let min_angle = (0..mesh.elements.len())
        .filter(|&e| kept[e].is_none())
        .map(|e| min_interior_angle(&mesh.triangle(e)))
        .fold(f64::INFINITY, f64::min);
    if min_angle < floor - 1e-9 {
        // A bad element at the loop: the old elements at its loop vertices
        // join the patch (the loop moves away from it) and the patch is
        // remeshed again; elsewhere the refinement could not do better.
        let bad_corners: Vec<usize> = (0..mesh.elements.len())
            .filter(|&e| kept[e].is_none() && min_interior_angle(&mesh.triangle(e)) < floor - 1e-9)
            .flat_map(|e| mesh.elements[e][..3].to_vec())
            .filter_map(|n| vertex_at.get(&key(mesh.nodes[n])).copied())
            .collect();
        let grow: Vec<usize> = bad_corners
            .iter()
            .filter(|&&v| on_loop[v])
            .flat_map(|&v| vertex_elements[v].iter().copied())
            .filter(|&e| !in_patch[e])
            .collect();
        // A retained old vertex inside the patch at a bad element (one the
        // removal rule kept beside a crack: the refinement cannot move it,
        // and its circumcentre encroaches the crack edge it crowds) is
        // removed in the next attempt.
        let crack_keys: Vec<[u64; 2]> = chains.iter().flatten().map(|&p| key(p)).collect();
        let removed_next: Vec<usize> = bad_corners
            .iter()
            .copied()
            .filter(|&v| {
                interior[v]
                    && !removed[v]
                    && geo[v] == v
                    && !domain.on_boundary(old.nodes[v], tol)
                    && !crack_keys.contains(&key(old.nodes[v]))
            })
            .collect();
        if grow.is_empty() && removed_next.is_empty() {
            return Err(Fallback::Quality(min_angle).into());
        }
        return Err(Attempt::Lost(
            Retry {
                elements: grow,
                removed: removed_next,
            },
            Fallback::Quality(min_angle),
        ));
    }
    let new = kept.iter().filter(|k| k.is_none()).count();
    Ok(Remeshed {
        mesh,
        kind: RemeshKind::Local {
            patch: patch.len(),
            kept: n_kept,
            new,
            min_angle_deg: min_angle,
        },
        kept,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::tri::mesh::subdivide_segment;

    fn sizing() -> MeshSizing {
        MeshSizing {
            h_tip: 0.02,
            h_crack: 0.05,
            h_far: 0.8,
            grading: 0.15,
            min_angle_deg: 25.0,
        }
    }

    /// Old domain, old stations, new domain, new stations.
    type Advanced = (
        CrackedDomain,
        Vec<Vec<[f64; 2]>>,
        CrackedDomain,
        Vec<Vec<[f64; 2]>>,
    );

    /// The 45° centre crack of the crack-path model's tests in an 8 × 8
    /// plate, advanced by Δs = 0.2 at both tips (kinked by `kink_deg`), or
    /// at the end tip only: (old domain, old stations, new domain, new stations).
    pub(crate) fn advanced(kink_deg: f64, both: bool, s: &MeshSizing) -> Advanced {
        let d = std::f64::consts::FRAC_1_SQRT_2;
        let crack = vec![[4.0 - d, 4.0 - d], [4.0, 4.0], [4.0 + d, 4.0 + d]];
        let old = CrackedDomain {
            width: 8.0,
            height: 8.0,
            crack: crack.clone(),
        };
        let st: Vec<Vec<[f64; 2]>> = crack
            .windows(2)
            .map(|w| subdivide_segment(w[0], w[1], s))
            .collect();
        let a = (45.0 + kink_deg).to_radians();
        let end = [4.0 + d + 0.2 * a.cos(), 4.0 + d + 0.2 * a.sin()];
        let mut new_crack = crack.clone();
        let mut new_st = st.clone();
        new_crack.push(end);
        new_st.push(subdivide_segment(crack[2], end, s));
        if both {
            let start = [4.0 - d - 0.2 * a.cos(), 4.0 - d - 0.2 * a.sin()];
            new_crack.insert(0, start);
            new_st.insert(0, subdivide_segment(start, crack[0], s));
        }
        let new = CrackedDomain {
            crack: new_crack,
            ..old.clone()
        };
        (old, st, new, new_st)
    }

    /// Conformity of a P2 mesh: every corner pair of an element edge is
    /// shared by at most two elements with one mid-side node; an edge of one
    /// element is a boundary edge or a crack face's edge; the areas sum to
    /// the domain's.
    fn assert_conforming(m: &TriMesh, area: f64) {
        let mut edges: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
        for el in &m.elements {
            for (k, [a, b]) in crate::numerics::tri::p2::EDGE_CORNERS.iter().enumerate() {
                let (a, b) = (el[*a], el[*b]);
                let e = edges.entry((a.min(b), a.max(b))).or_default();
                e.push(el[3 + k]);
            }
        }
        let mut single = 0;
        for (&(a, b), mids) in &edges {
            assert!(mids.len() <= 2, "edge {a}–{b} in {} elements", mids.len());
            if mids.len() == 2 {
                assert_eq!(mids[0], mids[1], "edge {a}–{b}: one mid-side node");
            } else {
                single += 1;
                let on_boundary = m
                    .boundary_edges
                    .iter()
                    .any(|be| be.nodes[1] == mids[0] && [be.nodes[0], be.nodes[2]].contains(&a));
                let on_crack = m
                    .crack_edges
                    .iter()
                    .any(|ce| ce.plus[1] == mids[0] || ce.minus[1] == mids[0]);
                assert!(on_boundary || on_crack, "edge {a}–{b} open inside");
            }
        }
        assert_eq!(single, m.boundary_edges.len() + 2 * m.crack_edges.len());
        let total: f64 = (0..m.elements.len()).map(|e| m.triangle(e).area).sum();
        assert!((total - area).abs() < 1e-10 * area, "area {total}");
    }

    /// Sorted positions of an element's six nodes.
    fn node_positions(m: &TriMesh, e: usize) -> Vec<[u64; 2]> {
        let mut v: Vec<[u64; 2]> = m.elements[e].iter().map(|&n| key(m.nodes[n])).collect();
        v.sort();
        v
    }

    /// A local remesh after one advance at each tip (kinks of 0°, −40°,
    /// 30°) and at one tip: it is local (no fallback), conforming, every
    /// old element outside the patch is in the new mesh with its six nodes
    /// at the same positions bit for bit, the old segments' crack edges are
    /// the same node positions, the new segment is a chain of crack edges,
    /// the patch's smallest angle is at least the floor and at least the
    /// global remesh's smallest angle on the crack minus nothing (measured
    /// below), the tips are at the new ends, and the same input gives the
    /// same mesh.
    #[test]
    fn a_local_remesh_keeps_the_mesh_outside_the_patch() {
        let s = sizing();
        for (kink, both) in [(0.0, true), (-40.0, true), (30.0, false)] {
            let (d0, st0, d1, st1) = advanced(kink, both, &s);
            let old = generate_subdivided(&d0, &st0, &[], &s).unwrap();
            let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
            let RemeshKind::Local {
                patch,
                kept,
                new,
                min_angle_deg,
            } = r.kind
            else {
                panic!("kink {kink}: {:?}", r.kind)
            };
            let m = &r.mesh;
            let global = generate_subdivided(&d1, &st1, &old.boundary_vertices(), &s).unwrap();
            eprintln!(
                "kink {kink}, both {both}: {} old elements, patch {patch} → {new}, kept {kept}; \
                 min angle patch {min_angle_deg:.2}, old {:.2}, global {:.2} ({} elements)",
                old.elements.len(),
                old.min_angle_deg,
                global.min_angle_deg,
                global.elements.len()
            );
            assert_eq!(kept + patch, old.elements.len());
            assert_eq!(kept + new, m.elements.len());
            assert_conforming(m, 64.0);
            assert!(min_angle_deg >= CRACK_FLOOR_DEG - 1e-9);
            assert!(m.min_angle_deg >= global.min_angle_deg.min(CRACK_FLOOR_DEG));
            // Kept elements: six nodes at the old positions.
            let mut seen = vec![false; old.elements.len()];
            for (e, k) in r.kept.iter().enumerate() {
                if let Some(o) = *k {
                    assert_eq!(node_positions(m, e), node_positions(&old, o));
                    seen[o] = true;
                }
            }
            assert_eq!(seen.iter().filter(|&&x| x).count(), kept);
            // Old crack edges: the same positions (both faces' nodes).
            let faces = |m: &TriMesh, ce: &super::super::mesh::CrackEdge| {
                [ce.plus, ce.minus].map(|f| f.map(|n| key(m.nodes[n])))
            };
            let new_faces: Vec<_> = m.crack_edges.iter().map(|ce| faces(m, ce)).collect();
            for ce in &old.crack_edges {
                let f = faces(&old, ce);
                // The old tip becomes a crack vertex: compare positions only.
                assert!(
                    new_faces.iter().any(|g| g[0] == f[0]),
                    "old crack edge lost"
                );
            }
            let links: usize = st1.iter().map(|st| st.len() + 1).sum();
            assert_eq!(m.crack_edges.len(), links);
            assert_eq!(m.tips.len(), 2);
            assert_eq!(m.tips[1].point, d1.crack[d1.crack.len() - 1]);
            assert_eq!(m.nodes[m.tips[1].node], m.tips[1].point);
            let again = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
            assert_eq!(again, r, "deterministic");
        }
    }

    /// The positions of the boundary edges' corners and their sides, sorted:
    /// the outer boundary's subdivision.
    fn boundary_subdivision(m: &TriMesh) -> Vec<([[u64; 2]; 2], u8)> {
        let mut v: Vec<_> = m
            .boundary_edges
            .iter()
            .map(|b| {
                let mut c = [key(m.nodes[b.nodes[0]]), key(m.nodes[b.nodes[2]])];
                c.sort();
                (c, b.side as u8)
            })
            .collect();
        v.sort();
        v
    }

    /// The outer boundary of `m` refines that of `old`: every old boundary
    /// vertex is one of `m`'s, and every boundary edge of `m` lies inside an
    /// old boundary edge on the same side (an old edge kept, or split).
    /// Returns the number of old boundary edges that were split.
    fn assert_refines_boundary(m: &TriMesh, old: &TriMesh) -> usize {
        let bv: Vec<_> = m.boundary_vertices().into_iter().map(key).collect();
        for v in old.boundary_vertices() {
            assert!(bv.contains(&key(v)), "old boundary vertex {v:?} lost");
        }
        let old_edges = boundary_subdivision(old);
        let inside_old = |p: [f64; 2], q: [f64; 2], side: u8| {
            old.boundary_edges.iter().position(|b| {
                let (a, c) = (old.nodes[b.nodes[0]], old.nodes[b.nodes[2]]);
                let within = |x: [f64; 2]| {
                    let t = |k: usize| (x[k] - a[k]) * (c[k] - a[k]);
                    let len2 = (c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2);
                    let cross = (c[0] - a[0]) * (x[1] - a[1]) - (c[1] - a[1]) * (x[0] - a[0]);
                    cross.abs() <= 1e-12 * len2 && (0.0..=len2).contains(&(t(0) + t(1)))
                };
                b.side as u8 == side && within(p) && within(q)
            })
        };
        let mut split = std::collections::BTreeSet::new();
        for b in &m.boundary_edges {
            let (p, q) = (m.nodes[b.nodes[0]], m.nodes[b.nodes[2]]);
            let o = inside_old(p, q, b.side as u8).expect("a new boundary edge off the old ones");
            let mut c = [key(p), key(q)];
            c.sort();
            if !old_edges.contains(&(c, b.side as u8)) {
                split.insert(o);
            }
        }
        split.len()
    }

    /// A local remesh whose patch reaches the domain's boundary: local (no
    /// fallback), conforming with the domain's area, the outer boundary a
    /// refinement of the old one (old vertices kept, old edges kept or
    /// split where the new size field is finer), every kept element's
    /// six nodes at the old positions, at least one new element on the
    /// boundary (the patch does reach it), the angle floor met, the same
    /// input the same mesh. Returns the kind.
    fn assert_local_at_boundary(
        old: &TriMesh,
        d1: &CrackedDomain,
        st1: &[Vec<[f64; 2]>],
        s: &MeshSizing,
        radius: f64,
    ) -> RemeshKind {
        let r = remesh(Some(old), d1, st1, &[], s, RemeshMode::Local, radius).unwrap();
        let RemeshKind::Local {
            patch,
            kept,
            new,
            min_angle_deg,
        } = r.kind
        else {
            panic!("not local: {:?}", r.kind)
        };
        let m = &r.mesh;
        assert_eq!(kept + patch, old.elements.len());
        assert_eq!(kept + new, m.elements.len());
        assert_conforming(m, d1.width * d1.height);
        assert!(min_angle_deg >= CRACK_FLOOR_DEG.min(s.min_angle_deg) - 1e-9);
        assert_refines_boundary(m, old);
        let mut seen = 0;
        for (e, k) in r.kept.iter().enumerate() {
            if let Some(o) = *k {
                assert_eq!(node_positions(m, e), node_positions(old, o));
                seen += 1;
            }
        }
        assert_eq!(seen, kept);
        // The patch reaches the boundary: a new element has a boundary edge.
        let new_on_boundary = m.boundary_edges.iter().any(|b| {
            (0..m.elements.len())
                .any(|e| r.kept[e].is_none() && b.nodes.iter().all(|n| m.elements[e].contains(n)))
        });
        assert!(new_on_boundary, "the patch does not reach the boundary");
        let links: usize = st1.iter().map(|st| st.len() + 1).sum();
        assert_eq!(m.crack_edges.len(), links);
        let again = remesh(Some(old), d1, st1, &[], s, RemeshMode::Local, radius).unwrap();
        assert_eq!(again, r, "deterministic");
        eprintln!(
            "patch {patch} → {new}, kept {kept} of {}; min angle {min_angle_deg:.2}; {} boundary edges",
            old.elements.len(),
            m.boundary_edges.len()
        );
        r.kind
    }

    /// An edge notch of 0.3 from the left edge of the 8 × 8 plate at
    /// mid-height, advanced by Δs = 0.2 (kinks 0° and 30°) with the patch
    /// radius 2 Δs: the patch holds the whole notch and its mouth on the
    /// boundary (before the boundary was allowed in a patch this was the
    /// `Boundary` fallback), and the remesh is local.
    #[test]
    fn an_edge_notch_remeshes_locally_at_the_boundary() {
        let s = sizing();
        for kink in [0.0f64, 30.0] {
            let a = kink.to_radians();
            let end = [0.3 + 0.2 * a.cos(), 4.0 + 0.2 * a.sin()];
            let (d0, st0, d1, st1) = one_segment_advanced([[0.0, 4.0], [0.3, 4.0]], end, &s);
            let old = generate_subdivided(&d0, &st0, &[], &s).unwrap();
            assert_eq!(old.tips.len(), 1);
            let kind = assert_local_at_boundary(&old, &d1, &st1, &s, 0.4);
            eprintln!("edge notch, kink {kink}: {kind:?}");
            let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
            // The mouth: two nodes at (0, 4), one per face, both on the boundary.
            let mouth: Vec<usize> = (0..r.mesh.corner_count)
                .filter(|&n| r.mesh.nodes[n] == [0.0, 4.0])
                .collect();
            assert_eq!(mouth.len(), 2);
            assert_eq!(r.mesh.tips.len(), 1);
            assert_eq!(r.mesh.tips[0].point, end);
        }
    }

    /// A one-segment crack `crack` in the 8 × 8 plate advanced straight to
    /// `end`: (old domain, old stations, new domain, new stations).
    fn one_segment_advanced(crack: [[f64; 2]; 2], end: [f64; 2], s: &MeshSizing) -> Advanced {
        let d0 = CrackedDomain {
            width: 8.0,
            height: 8.0,
            crack: crack.to_vec(),
        };
        let st0 = vec![subdivide_segment(crack[0], crack[1], s)];
        let d1 = CrackedDomain {
            crack: vec![crack[0], crack[1], end],
            ..d0.clone()
        };
        let mut st1 = st0.clone();
        st1.push(subdivide_segment(crack[1], end, s));
        (d0, st0, d1, st1)
    }

    /// A crack tip near the corner (8, 8) of the plate advanced towards it:
    /// the patch of radius 0.4 holds the corner and runs along both sides
    /// meeting there; the remesh is local and refines the boundary (old vertices kept).
    #[test]
    fn a_tip_near_a_corner_remeshes_locally() {
        let s = sizing();
        let end = [7.6 + 0.2 * 0.8, 7.6 + 0.2 * 0.6];
        let (d0, st0, d1, st1) = one_segment_advanced([[7.0, 7.0], [7.6, 7.6]], end, &s);
        let old = generate_subdivided(&d0, &st0, &[], &s).unwrap();
        assert_local_at_boundary(&old, &d1, &st1, &s, 0.4);
        let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
        // The corner is a vertex of a new element.
        let corner = (0..r.mesh.corner_count)
            .find(|&n| r.mesh.nodes[n] == [8.0, 8.0])
            .expect("the corner is a vertex");
        assert!(
            (0..r.mesh.elements.len())
                .any(|e| r.kept[e].is_none() && r.mesh.elements[e][..3].contains(&corner)),
            "the corner is not in the patch"
        );
    }

    /// A tip advanced towards the top edge (0.3 → 0.1 from it, Δs = 0.2):
    /// the new tip's size field at the edge (h_tip + g·0.1 = 0.035) is finer
    /// than the old boundary edges there (graded for a tip 0.3 away, up to
    /// 0.065). The patch's boundary edges are split to the new size
    /// field, so the remesh is local (not a `Quality` fallback beside a
    /// coarse edge), the boundary refines the old one, and every new
    /// boundary edge within 0.3 of the new tip (inside the patch) is at most the size field
    /// where it lies.
    #[test]
    fn a_coarse_boundary_edge_in_the_patch_is_split() {
        let s = sizing();
        let end = [4.0, 7.9];
        let (d0, st0, d1, st1) = one_segment_advanced([[4.0, 7.0], [4.0, 7.7]], end, &s);
        let old = generate_subdivided(&d0, &st0, &[], &s).unwrap();
        assert_local_at_boundary(&old, &d1, &st1, &s, 0.4);
        let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
        let split = assert_refines_boundary(&r.mesh, &old);
        assert!(split > 0, "no old boundary edge was split");
        let tips = d1.tip_ends(1e-12);
        for b in &r.mesh.boundary_edges {
            let (p, q) = (r.mesh.nodes[b.nodes[0]], r.mesh.nodes[b.nodes[2]]);
            let mid = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
            if (mid[0] - end[0]).hypot(mid[1] - end[1]) < 0.3 {
                let len = (q[0] - p[0]).hypot(q[1] - p[1]);
                let h = [p, mid, q]
                    .map(|x| {
                        let (dt, dc) = d1.distances(x, &tips);
                        s.size(dt, dc)
                    })
                    .into_iter()
                    .fold(f64::INFINITY, f64::min);
                assert!(len <= h * (1.0 + 1e-9), "edge {len} > size {h} at {mid:?}");
            }
        }
        eprintln!("coarse boundary edge: {split} old boundary edges split");
    }

    /// The dynamic smoke's strip (2 × 0.2, edge notch of 0.1 at mid-height,
    /// its sizing) grown straight by `advances` steps of Δs = 0.05 from the
    /// notch, each mesh the local remesh of the one before (radius 2 Δs):
    /// the kinds of the remeshes.
    fn strip_grown(advances: usize) -> Vec<RemeshKind> {
        let s = MeshSizing {
            h_tip: 0.01,
            h_crack: 0.05,
            h_far: 0.05,
            grading: 0.15,
            min_angle_deg: 25.0,
        };
        let mut d = CrackedDomain {
            width: 2.0,
            height: 0.2,
            crack: vec![[0.0, 0.1], [0.1, 0.1]],
        };
        let mut st = vec![subdivide_segment(d.crack[0], d.crack[1], &s)];
        let mut mesh = generate_subdivided(&d, &st, &[], &s).unwrap();
        let mut kinds = Vec::new();
        for k in 1..=advances {
            let end = [0.1 + 0.05 * k as f64, 0.1];
            let tip = d.crack[d.crack.len() - 1];
            st.push(subdivide_segment(tip, end, &s));
            d.crack.push(end);
            let r = remesh(Some(&mesh), &d, &st, &[], &s, RemeshMode::Local, 0.1).unwrap();
            assert_conforming(&r.mesh, 0.4);
            kinds.push(r.kind);
            mesh = r.mesh;
        }
        kinds
    }

    /// The strip of the dynamic smoke grown straight by ten advances: every
    /// remesh is local. Before a retained old vertex at a bad element was
    /// removed, the first advance fell back as in the built-in
    /// (`Quality(19.11°)`: an old vertex 0.006 above a notch edge of 0.015,
    /// kept by the removal rule since it lies 0.048 from the new segment)
    /// and the second too (`Quality(19.86°)`).
    #[test]
    fn a_strip_grown_straight_remeshes_locally() {
        let kinds = strip_grown(10);
        for (k, kind) in kinds.iter().enumerate() {
            eprintln!("advance {}: {kind:?}", k + 1);
        }
        assert!(
            kinds.iter().all(|k| matches!(k, RemeshKind::Local { .. })),
            "{kinds:?}"
        );
    }

    /// An old mesh graded coarser (grading 0.2) than the size field of the
    /// remesh (0.15), the 45° crack of [`advanced`] advanced at both tips
    /// (kinks 0°, −40°): the patch's loop edges border kept elements made
    /// for the coarser field (up to twice the new size beside them). The
    /// remesh is local, conforming, keeps the kept elements' six nodes and
    /// meets the floor. Without the loop pieces' size bound the −40° case
    /// fell back (`Quality(18.98°)`: flat triangles of a centroid and a
    /// loop edge, e.g. 0.216 long where h = 0.134; and `Changed` without the
    /// kept edges' constraints too).
    #[test]
    fn a_loop_coarser_than_the_new_size_field_remeshes_locally() {
        let s = sizing();
        let coarse = MeshSizing { grading: 0.2, ..s };
        for kink in [0.0, -40.0] {
            let (d0, st0, d1, st1) = advanced(kink, true, &coarse);
            let old = generate_subdivided(&d0, &st0, &[], &coarse).unwrap();
            let st1: Vec<Vec<[f64; 2]>> = st1
                .iter()
                .zip(d1.crack.windows(2))
                .map(|(st, w)| {
                    if st0.contains(st) {
                        st.clone()
                    } else {
                        subdivide_segment(w[0], w[1], &s)
                    }
                })
                .collect();
            let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
            eprintln!("coarse loop, kink {kink}: {:?}", r.kind);
            let RemeshKind::Local {
                kept,
                min_angle_deg,
                ..
            } = r.kind
            else {
                panic!("kink {kink}: {:?}", r.kind)
            };
            assert_conforming(&r.mesh, 64.0);
            assert!(min_angle_deg >= CRACK_FLOOR_DEG - 1e-9);
            let mut seen = 0;
            for (e, k) in r.kept.iter().enumerate() {
                if let Some(o) = *k {
                    assert_eq!(node_positions(&r.mesh, e), node_positions(&old, o));
                    seen += 1;
                }
            }
            assert_eq!(seen, kept);
        }
    }

    /// The fallbacks: no old mesh, nothing new, and a tip that reaches the
    /// domain's boundary give the global remesh and say so; `Global` is global.
    #[test]
    fn fallbacks_are_global_and_named() {
        let s = sizing();
        let (d0, st0, d1, st1) = advanced(0.0, false, &s);
        let old = generate_subdivided(&d0, &st0, &[], &s).unwrap();
        let global = generate_subdivided(&d1, &st1, &[], &s).unwrap();
        let r = remesh(None, &d1, &st1, &[], &s, RemeshMode::Local, 0.4).unwrap();
        assert_eq!(r.kind, RemeshKind::Fallback(Fallback::NoPrevious));
        assert_eq!(r.mesh, global);
        let r = remesh(Some(&old), &d0, &st0, &[], &s, RemeshMode::Local, 0.4).unwrap();
        assert_eq!(r.kind, RemeshKind::Fallback(Fallback::NothingNew));
        let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Local, 4.5).unwrap();
        // A patch of nearly the whole plate, its loop along the boundary: local.
        assert!(matches!(r.kind, RemeshKind::Local { .. }), "{:?}", r.kind);
        // A tip that reaches the boundary away from an old boundary vertex:
        // a new boundary vertex, global.
        let crack = vec![[6.0, 3.7], [7.9, 3.7]];
        let e0 = CrackedDomain {
            crack: crack.clone(),
            ..d0.clone()
        };
        let et0 = vec![subdivide_segment(crack[0], crack[1], &s)];
        let e1 = CrackedDomain {
            crack: vec![crack[0], crack[1], [8.0, 3.7]],
            ..d0.clone()
        };
        let mut et1 = et0.clone();
        et1.push(subdivide_segment(crack[1], [8.0, 3.7], &s));
        let old_e = generate_subdivided(&e0, &et0, &[], &s).unwrap();
        let r = remesh(Some(&old_e), &e1, &et1, &[], &s, RemeshMode::Local, 0.2).unwrap();
        assert_eq!(r.kind, RemeshKind::Fallback(Fallback::Boundary));
        assert_eq!(r.mesh, generate_subdivided(&e1, &et1, &[], &s).unwrap());
        let r = remesh(Some(&old), &d1, &st1, &[], &s, RemeshMode::Global, 0.4).unwrap();
        assert_eq!((r.kind, &r.mesh), (RemeshKind::Global, &global));
        assert!(matches!(
            remesh(Some(&old), &d1, &st1[..1], &[], &s, RemeshMode::Local, 0.4),
            Err(MeshError::Stations { .. })
        ));
    }
}
