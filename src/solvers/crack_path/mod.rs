//! The paper's crack-path algorithm (§4, its ref. [31], Secchi & Schrefler;
//! PHYSICS.md §4, issue 23): a crack polyline in an unstructured P2 mesh,
//! advanced by Δs normal to the maximum principal stress where the Rankine
//! criterion is violated, the mesh rebuilt after each advance.
//!
//! The thin path, built so far: the mesh ([`crate::numerics::tri`]) and dry
//! plane-strain elasticity on it ([`elastic`]).

pub mod elastic;
#[cfg(test)]
mod verification;
