//! The global bundle's bursts without the kernel: the floor of `rupture
//! bench fbm`.
//!
//! Under equal load sharing and the quasi-static extremal drive the fibers
//! break in threshold order. With the thresholds sorted, x₍₀₎ ≤ x₍₁₎ ≤ …, the
//! external force that breaks fiber k while N − k fibers are intact is
//!
//! ```text
//! F_k = (N − k) x₍ₖ₎          (equal load sharing, σ = F / n_intact; PHYSICS.md §6)
//! ```
//!
//! A tick raises the force to F_k of the weakest intact fiber; the burst then
//! runs while the next fibers need less, F_j < F_k, and ends at the first j
//! with F_j ≥ F_k, the next record of the sequence F. Burst sizes are thus
//! the gaps between consecutive records (a record being F_j at least the
//! running maximum, the kernel's `threshold ≥ stress` stop), and the last
//! burst takes every fiber from the last record on. This is the few-line
//! numpy program of issue 26 (sort; F_k; bursts between records) in Rust.

/// Burst sizes, in order, of the global bundle with `thresholds` (sorted in
/// place, by `total_cmp`) under the quasi-static extremal drive.
pub fn record_bursts(thresholds: &mut [f64]) -> Vec<u64> {
    thresholds.sort_unstable_by(f64::total_cmp);
    let n = thresholds.len();
    let mut sizes = Vec::new();
    let mut record = f64::NEG_INFINITY;
    let mut start = 0;
    for (k, &x) in thresholds.iter().enumerate() {
        let force = (n - k) as f64 * x;
        if force >= record {
            if k > start {
                sizes.push((k - start) as u64);
            }
            record = force;
            start = k;
        }
    }
    if n > start {
        sizes.push((n - start) as u64);
    }
    sizes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bursts_run_between_records() {
        // N = 4: F = 4·0.1, 3·0.2, 2·0.25, 1·0.9 = 0.4, 0.6, 0.5, 0.9:
        // records at k = 0, 1, 3, so bursts 1, 2, 1.
        let mut x = [0.25, 0.9, 0.1, 0.2];
        assert_eq!(record_bursts(&mut x), vec![1, 2, 1]);
        assert_eq!(record_bursts(&mut []), Vec::<u64>::new());
        // Equal thresholds: F falls after the first, one burst of everything.
        assert_eq!(record_bursts(&mut [0.5; 5]), vec![5]);
    }
}
