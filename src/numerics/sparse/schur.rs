//! [`InterfaceSchur`]: repeated solves of a symmetric quasi-definite system
//! whose matrix changes only inside a small set I of "interface" unknowns,
//! by static condensation onto I.
//!
//! With the unknowns split into the rest R and the interface I,
//!
//! ```text
//! A = [ A_RR  A_RI     ]      S = A_II − A_IR A_RR⁻¹ A_RI   (the Schur complement),
//!     [ A_IR  A_II + Δ ]
//! ```
//!
//! A x = b is, in block elimination,
//!
//! ```text
//! y_R = A_RR⁻¹ b_R,   (S + Δ) x_I = b_I − A_IR y_R,   x_R = A_RR⁻¹ (b_R − A_RI x_I).
//! ```
//!
//! A_RR is factored once (sparse LDLᵀ, every pivot's sign checked) and S is
//! formed once as S = A_II − Wᵀ D⁻¹ W with W = L⁻¹ Pᵀ A_RI (A_RR = P L D Lᵀ
//! Pᵀ): the forward halves of the |I| solves A_RR⁻¹ A_RI, each a sparse
//! forward solve that visits only the elimination-tree paths of its column's
//! rows, and their Gram products, one per supernode (the lattice's Woodbury
//! columns, `supernodal`; no backward half, no dense n-vector per column);
//! every later solve with a new Δ costs a dense
//! LDLᵀ of the |I| × |I| matrix S + Δ and at most two sparse solves (one when
//! b_R repeats, as it does inside a nonlinear iteration). A subset of I can
//! be held at zero (a homogeneous constraint that switches off, e.g. a crack
//! path whose ligament is released node by node): its rows and columns are
//! dropped from S + Δ, which is then the Schur complement of the system
//! without those unknowns. The dense LDLᵀ has no pivoting and checks each
//! pivot as [`LdltFactor`] does (zero, tiny against its row of S + Δ,
//! non-finite, or of the wrong sign), in the order I is given: R first and
//! then I is one elimination order of A, so the sign check is the
//! quasi-definite check of A in that order, and by Haynsworth's inertia
//! additivity In(A) = In(A_RR) + In(S + Δ): with I ordered so that its
//! negative pivots come first, all signs right is exactly A having as many
//! positive and negative eigenvalues as `signs` says (Sylvester).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::{
    LdltParams, LdltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::cholesky::ldlt::solve::solve_in_place_with_conj;
use faer::{Auto, Conj, Mat, Par, Spec};

use super::FactorError;
use super::ldlt::{LdltFactor, PIVOT_RTOL};
use super::matrix::{SymMatrix, index};
use super::supernodal::WStore;

/// Where an unknown of A sits in the split.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    Rest(usize),
    Interface(usize),
}

/// A symmetric quasi-definite system condensed onto an interface set I (see the module docs).
pub struct InterfaceSchur {
    n: usize,
    /// Original index of each rest unknown.
    rest: Vec<usize>,
    /// Original index of each interface unknown, in the elimination order.
    interface: Vec<usize>,
    /// Expected pivot sign of each interface unknown.
    signs: Vec<i8>,
    /// LDLᵀ of A_RR.
    factor: LdltFactor,
    /// The entries of A_RI as (rest position, interface position, value).
    coupling: Vec<(usize, usize, f64)>,
    /// S = A_II − A_IR A_RR⁻¹ A_RI (|I| × |I|, symmetric).
    schur: Mat<f64>,
    /// (b_R, A_RR⁻¹ b_R) of the last solve.
    cache: Option<(Vec<f64>, Vec<f64>)>,
    /// Sparse solves with A_RR so far (the one-time ones that form S included).
    sparse_solves: u64,
    /// Dense LDLᵀ factorizations of S + Δ so far.
    dense_factorizations: u64,
}

impl InterfaceSchur {
    /// Factor A_RR and form S. `signs`: the expected pivot sign of every
    /// unknown of `a` (+1 displacement, −1 pressure); `interface`: the
    /// indices of I, in the order their dense pivots are taken.
    pub fn new(a: &SymMatrix, signs: &[i8], interface: &[usize]) -> Result<Self, FactorError> {
        let n = a.n;
        if signs.len() != n {
            return Err(FactorError::Pattern(format!(
                "signs has length {}, matrix has n = {n}",
                signs.len()
            )));
        }
        let mut slot: Vec<Option<Slot>> = vec![None; n];
        for (k, &i) in interface.iter().enumerate() {
            if i >= n || slot[i].is_some() {
                return Err(FactorError::Pattern(format!(
                    "interface index {i} out of range or repeated (n = {n})"
                )));
            }
            slot[i] = Some(Slot::Interface(k));
        }
        let mut rest = Vec::with_capacity(n - interface.len());
        for (i, s) in slot.iter_mut().enumerate() {
            if s.is_none() {
                *s = Some(Slot::Rest(rest.len()));
                rest.push(i);
            }
        }
        let slot: Vec<Slot> = slot.into_iter().flatten().collect();
        let m = interface.len();
        // Split the stored upper triangle: A_RR (kept sparse, in the rest's
        // order, which preserves row ≤ column), A_RI and A_II (dense, both triangles).
        let (mut col_ptr, mut row_idx, mut values) = (vec![0], Vec::new(), Vec::new());
        let mut coupling = Vec::new();
        let mut a_ii = Mat::<f64>::zeros(m, m);
        let mut rr_cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); rest.len()];
        for c in 0..n {
            for k in a.col_ptr[c] as usize..a.col_ptr[c + 1] as usize {
                let (r, v) = (a.row_idx[k] as usize, a.values[k]);
                match (slot[r], slot[c]) {
                    (Slot::Rest(i), Slot::Rest(j)) => rr_cols[j].push((i, v)),
                    (Slot::Rest(i), Slot::Interface(j)) | (Slot::Interface(j), Slot::Rest(i)) => {
                        coupling.push((i, j, v))
                    }
                    (Slot::Interface(i), Slot::Interface(j)) => {
                        a_ii[(i, j)] += v;
                        if i != j {
                            a_ii[(j, i)] += v;
                        }
                    }
                }
            }
        }
        for col in rr_cols {
            for (i, v) in col {
                row_idx.push(index(i));
                values.push(v);
            }
            col_ptr.push(index(row_idx.len()));
        }
        let a_rr = SymMatrix {
            n: rest.len(),
            col_ptr,
            row_idx,
            values,
        };
        let rest_signs: Vec<i8> = rest.iter().map(|&i| signs[i]).collect();
        let factor = LdltFactor::new(&a_rr, Some(rest_signs)).map_err(|e| match e {
            FactorError::Singular { pivot, value } => FactorError::Singular {
                pivot: rest[pivot],
                value,
            },
            FactorError::WrongInertia {
                pivot,
                value,
                expected_sign,
            } => FactorError::WrongInertia {
                pivot: rest[pivot],
                value,
                expected_sign,
            },
            other => other,
        })?;
        // S = A_II − A_IR A_RR⁻¹ A_RI = A_II − Wᵀ D⁻¹ W with W = L⁻¹ Pᵀ A_RI:
        // the forward halves of the |I| solves, each visiting only the
        // elimination-tree paths of its column's rows (A_RI is the coupling
        // of the interface to its neighbours), and the Gram rows of W.
        let mut by_column: Vec<(Vec<usize>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); m];
        for &(r, j, v) in &coupling {
            by_column[j].0.push(r);
            by_column[j].1.push(v);
        }
        let mut schur = a_ii;
        let mut w = WStore::default();
        let cols: Vec<(&[usize], &[f64])> =
            by_column.iter().map(|(r, v)| (&r[..], &v[..])).collect();
        factor.forward_sparse(&cols, &mut w);
        let sparse_solves = m as u64;
        for (i, row) in factor.gram_rows(&w, 0).iter().enumerate() {
            for (j, g) in row.iter().enumerate() {
                schur[(i, j)] -= g;
            }
        }
        for j in 0..m {
            for i in 0..j {
                let s = 0.5 * (schur[(i, j)] + schur[(j, i)]);
                schur[(i, j)] = s;
                schur[(j, i)] = s;
            }
        }
        Ok(Self {
            n,
            signs: interface.iter().map(|&i| signs[i]).collect(),
            rest,
            interface: interface.to_vec(),
            factor,
            coupling,
            schur,
            cache: None,
            sparse_solves,
            dense_factorizations: 0,
        })
    }

    /// Dimension n of A.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of interface unknowns |I|.
    pub fn interface_len(&self) -> usize {
        self.interface.len()
    }

    /// The LDLᵀ of A_RR (its cost-model numbers).
    pub fn rest_factor(&self) -> &LdltFactor {
        &self.factor
    }

    /// Sparse solves with A_RR so far, the |I| sparse forward solves that formed S counted as |I|.
    pub fn sparse_solves(&self) -> u64 {
        self.sparse_solves
    }

    /// Dense factorizations of S + Δ so far.
    pub fn dense_factorizations(&self) -> u64 {
        self.dense_factorizations
    }

    /// Solve (A + Δ) x = b in place (b on entry, x on exit) with the
    /// interface unknowns whose `active` flag is false held at zero (their
    /// equations dropped; x is 0 there). `delta`: entries (p, q, v) of Δ in
    /// interface positions (0..|I|), both triangles listed for p ≠ q;
    /// entries on inactive unknowns are ignored.
    ///
    /// # Panics
    /// If `b` does not have length n or `active` length |I| (a caller indexing bug).
    pub fn solve_in_place(
        &mut self,
        active: &[bool],
        delta: &[(usize, usize, f64)],
        b: &mut [f64],
    ) -> Result<(), FactorError> {
        self.solve_interface_in_place(active, delta, b)?;
        self.rest_from_interface(b)
    }

    /// The interface part of [`Self::solve_in_place`] alone: x_I written
    /// over b_I (0 at the inactive unknowns), b_R left as it was for
    /// [`Self::rest_from_interface`]. One dense LDLᵀ, and one sparse solve
    /// when b_R differs from the last call's.
    ///
    /// # Panics
    /// As [`Self::solve_in_place`].
    pub fn solve_interface_in_place(
        &mut self,
        active: &[bool],
        delta: &[(usize, usize, f64)],
        b: &mut [f64],
    ) -> Result<(), FactorError> {
        assert_eq!(
            b.len(),
            self.n,
            "InterfaceSchur::solve_interface_in_place: wrong length"
        );
        assert_eq!(active.len(), self.interface.len(), "active: wrong length");
        // y_R = A_RR⁻¹ b_R (reused while b_R repeats bit for bit).
        let b_r: Vec<f64> = self.rest.iter().map(|&i| b[i]).collect();
        let y_r = match &self.cache {
            Some((c, y)) if super::vector::same_bits(c, &b_r) => y.clone(),
            _ => {
                let mut y = b_r.clone();
                self.factor.solve_in_place(&mut y);
                self.sparse_solves += 1;
                self.cache = Some((b_r.clone(), y.clone()));
                y
            }
        };
        // The active interface F and its dense system (S + Δ)_FF x_F = b_F − A_FR y_R.
        let mut pos = vec![usize::MAX; self.interface.len()];
        let free: Vec<usize> = (0..self.interface.len()).filter(|&k| active[k]).collect();
        for (f, &k) in free.iter().enumerate() {
            pos[k] = f;
        }
        let mf = free.len();
        let mut t = Mat::<f64>::from_fn(mf, mf, |i, j| self.schur[(free[i], free[j])]);
        for &(p, q, v) in delta {
            if let (Some(&i), Some(&j)) = (pos.get(p), pos.get(q))
                && i != usize::MAX
                && j != usize::MAX
            {
                t[(i, j)] += v;
            }
        }
        let mut x_f = Mat::<f64>::from_fn(mf, 1, |f, _| b[self.interface[free[f]]]);
        for &(r, k, v) in &self.coupling {
            if pos[k] != usize::MAX {
                x_f[(pos[k], 0)] -= v * y_r[r];
            }
        }
        if mf > 0 {
            self.dense_ldlt(&mut t, &free)?;
            let mut mem = MemBuffer::new(
                faer::linalg::cholesky::ldlt::solve::solve_in_place_scratch::<f64>(mf, 1, Par::Seq),
            );
            solve_in_place_with_conj(
                t.as_ref(),
                t.diagonal(),
                Conj::No,
                x_f.as_mut(),
                Par::Seq,
                MemStack::new(&mut mem),
            );
        }
        for (k, &i) in self.interface.iter().enumerate() {
            b[i] = if pos[k] == usize::MAX {
                0.0
            } else {
                x_f[(pos[k], 0)]
            };
        }
        if let Some(k) = (0..self.interface.len()).find(|&k| !b[self.interface[k]].is_finite()) {
            return Err(FactorError::NonFinite(format!(
                "unknown {} of the solution",
                self.interface[k]
            )));
        }
        Ok(())
    }

    /// The rest of a solution from its interface part:
    /// x_R = A_RR⁻¹ (b_R − A_RI x_I), with b_R read from `x`'s rest entries
    /// (as [`Self::solve_interface_in_place`] leaves them) and x_I from its
    /// interface entries; x_R is written over b_R. One sparse solve.
    ///
    /// # Panics
    /// If `x` does not have length n (a caller indexing bug).
    pub fn rest_from_interface(&mut self, x: &mut [f64]) -> Result<(), FactorError> {
        assert_eq!(
            x.len(),
            self.n,
            "InterfaceSchur::rest_from_interface: wrong length"
        );
        let mut x_r: Vec<f64> = self.rest.iter().map(|&i| x[i]).collect();
        for &(r, k, v) in &self.coupling {
            x_r[r] -= v * x[self.interface[k]];
        }
        self.factor.solve_in_place(&mut x_r);
        self.sparse_solves += 1;
        for (k, &i) in self.rest.iter().enumerate() {
            x[i] = x_r[k];
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(FactorError::NonFinite(format!(
                "unknown {i} of the solution"
            )));
        }
        Ok(())
    }

    /// LDLᵀ of the dense symmetric `t` in place (no pivoting) with the checks
    /// of [`LdltFactor`]: every pivot finite, above [`PIVOT_RTOL`] times the
    /// largest entry of its row of `t`, and of the sign of its unknown.
    fn dense_ldlt(&mut self, t: &mut Mat<f64>, free: &[usize]) -> Result<(), FactorError> {
        let mf = t.nrows();
        let row_max: Vec<f64> = (0..mf)
            .map(|i| (0..mf).map(|j| t[(i, j)].abs()).fold(0.0, f64::max))
            .collect();
        let params: Spec<LdltParams, f64> = Spec::new(<LdltParams as Auto<f64>>::auto());
        let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(mf, Par::Seq, params));
        let res = cholesky_in_place(
            t.as_mut(),
            LdltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            params,
        );
        self.dense_factorizations += 1;
        let original = |f: usize| self.interface[free[f]];
        if let Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) = res {
            return Err(FactorError::Singular {
                pivot: original(index.min(mf - 1)),
                value: 0.0,
            });
        }
        for f in 0..mf {
            let d = t[(f, f)];
            if !d.is_finite() {
                return Err(FactorError::NonFinite(format!(
                    "pivot of row {} is {d}",
                    original(f)
                )));
            }
            if d == 0.0 || d.abs() <= PIVOT_RTOL * row_max[f] {
                return Err(FactorError::Singular {
                    pivot: original(f),
                    value: d,
                });
            }
            let expected = self.signs[free[f]];
            if (expected > 0) != (d > 0.0) {
                return Err(FactorError::WrongInertia {
                    pivot: original(f),
                    value: d,
                    expected_sign: expected,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::sparse::testing::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    /// The condensed solve equals the direct LDLᵀ solve of the same
    /// matrix (with Δ added, and with part of the interface held at zero).
    #[test]
    fn condensed_solve_matches_the_direct_factorization() {
        let lat = lattice(12, 10, 1, None);
        let a = &lat.a;
        let n = a.n();
        // Interface: a handful of displacement and pressure unknowns, u first.
        let mut iface: Vec<usize> = (0..n).filter(|&i| lat.signs[i] > 0).step_by(37).collect();
        iface.extend((0..n).filter(|&i| lat.signs[i] < 0).step_by(23));
        let mut s = InterfaceSchur::new(a, &lat.signs, &iface).unwrap();
        assert_eq!(s.sparse_solves(), iface.len() as u64);
        let mut rng = Pcg64::seed_from_u64(3);
        let r = random_vec(&mut rng, n);
        // Δ: springs on the interface displacements, a coupling among two pressures.
        let m = iface.len();
        let np = iface.iter().filter(|&&i| lat.signs[i] < 0).count();
        let mut delta = Vec::new();
        for k in 0..m - np {
            delta.push((k, k, 0.5 + k as f64 * 0.01));
        }
        delta.push((m - np, m - np + 1, -0.05));
        delta.push((m - np + 1, m - np, -0.05));
        for hold in [false, true] {
            let active: Vec<bool> = (0..m).map(|k| !(hold && k % 3 == 1)).collect();
            // Direct: the same matrix with Δ, the held unknowns' rows and
            // columns replaced by the identity, b zero there.
            let mut b = crate::numerics::sparse::TripletBuilder::new(n);
            for c in 0..n {
                for k in a.col_ptr[c] as usize..a.col_ptr[c + 1] as usize {
                    let rr = a.row_idx[k] as usize;
                    let held = |i: usize| {
                        iface
                            .iter()
                            .position(|&x| x == i)
                            .is_some_and(|p| !active[p])
                    };
                    if held(rr) || held(c) {
                        continue;
                    }
                    b.add_sym(rr, c, a.values[k]);
                }
            }
            for &(p, q, v) in &delta {
                if active[p] && active[q] {
                    b.add(iface[p], iface[q], v);
                }
            }
            let mut rhs = r.clone();
            for (k, &i) in iface.iter().enumerate() {
                if !active[k] {
                    b.add(i, i, f64::from(lat.signs[i]));
                    rhs[i] = 0.0;
                }
            }
            let direct = LdltFactor::new(&b.build(), Some(lat.signs.clone())).unwrap();
            let mut x_direct = rhs.clone();
            direct.solve_in_place(&mut x_direct);
            let mut x = r.clone();
            s.solve_in_place(&active, &delta, &mut x).unwrap();
            let diff = rel_diff(&x, &x_direct);
            assert!(diff <= 1e-12, "hold {hold}: difference {diff:e}");
        }
        // The second solve with the same b_R reused A_RR⁻¹ b_R: one sparse solve, not two.
        let before = s.sparse_solves();
        let mut x = r.clone();
        s.solve_in_place(&vec![true; m], &delta, &mut x).unwrap();
        assert_eq!(s.sparse_solves() - before, 1);
        assert_eq!(s.dense_factorizations(), 3);
    }

    /// The interface part alone leaves b_R in place and solves no more than
    /// the y_R of a new b_R; the rest formed from it afterwards is
    /// `solve_in_place`'s bit for bit, with part of the interface held.
    #[test]
    fn the_interface_part_and_the_rest_make_the_whole_solve() {
        let lat = lattice(10, 8, 1, None);
        let a = &lat.a;
        let n = a.n();
        let mut iface: Vec<usize> = (0..n).filter(|&i| lat.signs[i] > 0).step_by(29).collect();
        iface.extend((0..n).filter(|&i| lat.signs[i] < 0).step_by(19));
        let m = iface.len();
        let delta: Vec<(usize, usize, f64)> = (0..m)
            .filter(|&k| lat.signs[iface[k]] > 0)
            .map(|k| (k, k, 0.3))
            .collect();
        let active: Vec<bool> = (0..m).map(|k| k % 4 != 2).collect();
        let mut rng = Pcg64::seed_from_u64(11);
        let r = random_vec(&mut rng, n);
        let mut whole = InterfaceSchur::new(a, &lat.signs, &iface).unwrap();
        let mut x_whole = r.clone();
        whole.solve_in_place(&active, &delta, &mut x_whole).unwrap();
        let mut split = InterfaceSchur::new(a, &lat.signs, &iface).unwrap();
        let before = split.sparse_solves();
        let mut x = r.clone();
        split
            .solve_interface_in_place(&active, &delta, &mut x)
            .unwrap();
        assert_eq!(split.sparse_solves() - before, 1, "y_R only");
        for i in (0..n).filter(|i| !iface.contains(i)) {
            assert_eq!(x[i].to_bits(), r[i].to_bits(), "b_R kept at {i}");
        }
        for (k, &i) in iface.iter().enumerate() {
            assert_eq!(x[i].to_bits(), x_whole[i].to_bits(), "x_I at {i}");
            if !active[k] {
                assert_eq!(x[i], 0.0);
            }
        }
        split.rest_from_interface(&mut x).unwrap();
        assert_eq!(split.sparse_solves() - before, 2);
        assert!(
            x.iter()
                .zip(&x_whole)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }

    /// S formed from the sparse forward solves and their Gram products is
    /// the Schur complement of full solves, A_II − A_IR (A_RR⁻¹ A_RI), to
    /// round-off (10⁻¹² of its largest entry), and the flop estimate the
    /// crack iteration condenses by (`cost::interface_schur_flops`) is below
    /// the |I| full solves it replaces.
    #[test]
    fn the_schur_complement_is_that_of_full_solves() {
        let lat = lattice(12, 10, 1, None);
        let a = &lat.a;
        let n = a.n();
        let mut iface: Vec<usize> = (0..n).filter(|&i| lat.signs[i] > 0).step_by(29).collect();
        iface.extend((0..n).filter(|&i| lat.signs[i] < 0).step_by(17));
        let s = InterfaceSchur::new(a, &lat.signs, &iface).unwrap();
        let m = iface.len();
        let mut z: Vec<Vec<f64>> = vec![vec![0.0; s.rest.len()]; m];
        for &(r, j, v) in &s.coupling {
            z[j][r] += v;
        }
        s.factor.solve_many_in_place(&mut z);
        let mut reference = Mat::<f64>::zeros(m, m);
        for (p, &i) in iface.iter().enumerate() {
            for (q, &j) in iface.iter().enumerate() {
                reference[(p, q)] = dense_entry(a, i, j);
            }
        }
        for &(r, i, v) in &s.coupling {
            for j in 0..m {
                reference[(i, j)] -= v * z[j][r];
            }
        }
        let scale = (0..m)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| reference[(i, j)].abs())
            .fold(0.0, f64::max);
        let worst = (0..m)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| (s.schur[(i, j)] - reference[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-12 * scale, "{worst:e} against {scale:e}");
        let f = LdltFactor::new(a, Some(lat.signs.clone())).unwrap();
        let estimate = crate::numerics::sparse::interface_schur_flops(&f, &iface);
        let full = m as f64 * f.solve_flops();
        assert!(
            estimate > 0.0 && estimate < full,
            "{estimate:e} against {full:e}"
        );
    }

    /// Entry (i, j) of the symmetric matrix whose upper triangle `a` stores.
    fn dense_entry(a: &SymMatrix, i: usize, j: usize) -> f64 {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        (a.col_ptr[c] as usize..a.col_ptr[c + 1] as usize)
            .find(|&k| a.row_idx[k] as usize == r)
            .map_or(0.0, |k| a.values[k])
    }

    /// A spring that makes the interface displacement block indefinite is
    /// reported as a wrong-inertia pivot at that unknown, as the sparse LDLᵀ does.
    #[test]
    fn a_negative_interface_pivot_is_wrong_inertia() {
        let lat = lattice(8, 8, 1, None);
        let n = lat.a.n();
        let u0 = (0..n).find(|&i| lat.signs[i] > 0).unwrap();
        let mut s = InterfaceSchur::new(&lat.a, &lat.signs, &[u0]).unwrap();
        let big = -10.0 * lat.a.get(u0, u0).abs();
        let mut x = vec![1.0; n];
        match s.solve_in_place(&[true], &[(0, 0, big)], &mut x) {
            Err(FactorError::WrongInertia { pivot, .. }) => assert_eq!(pivot, u0),
            other => panic!("expected wrong inertia, got {other:?}"),
        }
    }
}
