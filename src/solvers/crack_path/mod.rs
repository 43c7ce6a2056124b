//! The paper's crack-path algorithm (§4, its ref. [31], Secchi & Schrefler;
//! PHYSICS.md §4, issue 23): a crack polyline in an unstructured P2 mesh,
//! advanced by Δs normal to the maximum principal stress where the Rankine
//! criterion is violated, the mesh rebuilt after each advance.
//!
//! The thin path, built so far: the mesh ([`crate::numerics::tri`]), dry
//! plane-strain elasticity on it ([`elastic`]) and the tip rule ([`tip`]:
//! the stress read on a ring of radius r_c around the tip, the advance
//! normal to σ₁ where the hoop stress peaks, Rankine against f_t), the same
//! on any mesh, and a dry quasi-static handler that advances the tips in
//! the kernel's cascade and remeshes after every advance ([`model`]).
//! Checks against Sneddon and Erdogan & Sih: docs/validation-crack-path.md.

pub mod elastic;
pub mod model;
pub mod poro;
pub mod tip;
pub mod transfer;
#[cfg(test)]
mod verification;
