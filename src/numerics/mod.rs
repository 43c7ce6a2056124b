//! Numerics shared by the solvers: quadrature, shape functions, the GN22
//! time integrator, sparse LDLᵀ factorizations with low-rank updates, and
//! amplitude spectra of sampled signals, and unstructured
//! P2 triangle meshes of cracked rectangles.

pub mod gn22;
pub mod quadrature;
pub mod shape;
pub mod sparse;
pub mod spectrum;
pub mod tri;

/// Seeded uniform numbers for the numerics unit tests.
#[cfg(test)]
pub(crate) mod testing {
    use rand::{RngExt, SeedableRng};

    /// A deterministic uniform generator: PCG-64 seeded by `seed_from_u64`
    /// (numerics never draws from the kernel's streams).
    pub struct Rng(rand_pcg::Pcg64);

    impl Rng {
        /// The generator for `seed`.
        pub fn new(seed: u64) -> Self {
            Rng(rand_pcg::Pcg64::seed_from_u64(seed))
        }

        /// A uniform number in [lo, hi).
        pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.0.random::<f64>()
        }
    }
}
