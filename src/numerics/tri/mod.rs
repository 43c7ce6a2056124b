//! Unstructured triangle meshes of a cracked rectangle, and the six-node
//! (P2) triangle.
//!
//! Contract:
//! * [`mesh::generate`] meshes the rectangle [0, W] × [0, H] with a crack
//!   polyline as constraint edges (constrained Delaunay triangulation with
//!   Ruppert refinement, the `spade` crate), the element size graded towards
//!   the crack tips and along the crack ([`mesh::MeshSizing`]);
//! * the result is a P2 mesh: corner nodes, then one mid-edge node per edge;
//!   the crack faces carry duplicated nodes (one copy per side), the tips do
//!   not (both faces meet there);
//! * the same input gives the same mesh, node for node (no randomness, no
//!   hash-order dependence: nodes follow the triangulation's vertex and edge
//!   indices).
//!
//! [`p2`] holds the shape functions and the triangle quadrature rules.

pub mod local;
pub mod locate;
pub mod mesh;
pub mod p2;
