//! The primal-dual KKT system of the interior-point method, factorised by faer's sparse
//! LDLᵀ with its inertia counted:
//!
//! ```text
//! [ D + H    J̃ᵀ   ] [ dζ ]     [ r_d ]
//! [ J̃      −δ_c I ] [ dy ]  = −[ r_p ]
//! ```
//!
//! on the free variables (D a diagonal per variable: the objective's P, the barrier's Σ and
//! the inertia correction δ_w; H the Lagrangian curvature blocks; J̃ the scaled constraint
//! Jacobian). Its pattern is fixed for a transcription, so the ordering (AMD) and the
//! symbolic factorisation are done once — and kept in a [`Workspace`] for the next solve of the
//! same pattern — and every iteration only refactors the values. A matrix whose graph falls
//! into independent parts ([`crate::numerics::components`]: a whole-body model's legs) is
//! factorised and solved block by block, the blocks side by side on rayon's threads; the
//! blocks depend on the pattern only, so the steps are the same whatever the thread count.
//!
//! The step is a descent direction of the barrier problem only when the matrix has n positive
//! and m negative eigenvalues (Wächter & Biegler 2006, §3.1); an LDLᵀ factorisation gives the
//! inertia from the signs of D (Sylvester's law), and [`KktSystem::factor`] reports whether it
//! is right, so that the caller raises δ_w until it is.
//!
//! Wächter, A. & Biegler, L. T. (2006). On the implementation of an interior-point filter
//! line-search algorithm for large-scale nonlinear programming. Mathematical Programming
//! 106(1), 25–57.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::numerics::components::independent_parts;
use crate::ocp::backend::scp::hessian::HessianBlocks;

/// Where the entries of the KKT matrix come from, and where each goes in the CSC values.
struct Slots {
    /// Per free variable: its diagonal's position.
    diagonal: Vec<usize>,
    /// (point, pair of the Hessian pattern) of every Hessian entry between free variables,
    /// and its position.
    hessian: Vec<(usize, usize, usize)>,
    /// (index into the Jacobian pattern, position) of every entry on a free variable.
    jacobian: Vec<(usize, usize)>,
    /// Per constraint row: its diagonal's position.
    rows: Vec<usize>,
}

/// What a KKT system's pattern is built from: two systems with equal keys have the same
/// pattern, ordering and symbolic factorisation.
#[derive(Debug, Clone, PartialEq)]
struct PatternKey {
    variables: usize,
    free: Vec<usize>,
    rows: usize,
    jacobian: Vec<(usize, usize)>,
    hessian: Vec<(usize, usize)>,
    width: usize,
    points: usize,
}

/// What successive interior-point solves of transcriptions with the same pattern share (the
/// trial final times of a free-time search, the restarts of one solve): the KKT system, whose
/// ordering (AMD) and symbolic factorisation cost about as much as all the numeric
/// factorisations of a small solve. Results are the same with or without it, bit for bit.
#[derive(Default)]
pub struct Workspace {
    kkt: Option<KktSystem>,
}

impl Workspace {
    /// The system for `n` variables of which `free` move, `m` constraint rows with the
    /// Jacobian pattern `jacobian_pattern` (row, column), and the Hessian blocks' pattern of
    /// `hessian` (points of `hessian.width()` variables each): the kept one if its pattern is
    /// the same, a new one otherwise.
    pub(super) fn kkt(
        &mut self,
        n: usize,
        free: &[usize],
        m: usize,
        jacobian_pattern: &[(usize, usize)],
        hessian: &HessianBlocks,
    ) -> Result<KktSystem> {
        let key = PatternKey::new(n, free, m, jacobian_pattern, hessian);
        match self.kkt.take() {
            Some(mut kept) if kept.key == key => {
                kept.factored = false;
                Ok(kept)
            }
            _ => KktSystem::with_key(key),
        }
    }

    /// Keeps `kkt` for the next solve.
    pub(super) fn keep(&mut self, kkt: KktSystem) {
        self.kkt = Some(kkt);
    }
}

impl PatternKey {
    fn new(
        n: usize,
        free: &[usize],
        m: usize,
        jacobian_pattern: &[(usize, usize)],
        hessian: &HessianBlocks,
    ) -> Self {
        Self {
            variables: n,
            free: free.to_vec(),
            rows: m,
            jacobian: jacobian_pattern.to_vec(),
            hessian: hessian.pattern().to_vec(),
            width: hessian.width(),
            points: hessian.values.len(),
        }
    }
}

/// One diagonal block of the KKT matrix (the whole matrix unless it falls apart) with its
/// ordering and factorisation.
struct Block {
    /// The system's unknowns in the block, ascending: its order before AMD.
    unknowns: Vec<usize>,
    symbolic: SymbolicSparseColMat<usize>,
    /// Where the block's values start among the system's.
    offset: usize,
    cholesky: SymbolicCholesky<usize>,
    factor_values: Vec<f64>,
    memory: MemBuffer,
    /// The right-hand side in the block's order.
    rhs: Vec<f64>,
}

/// The KKT matrix of one transcription and its factorisation.
pub(super) struct KktSystem {
    /// The pattern's inputs.
    key: PatternKey,
    /// Column of each variable in the system, or `usize::MAX` for a fixed one.
    column_of: Vec<usize>,
    slots: Slots,
    /// The blocks' values (upper triangles, CSC, one block after another), rewritten by every
    /// factorisation.
    values: Vec<f64>,
    blocks: Vec<Block>,
    /// Whether the blocks hold a factorisation.
    factored: bool,
}

impl Block {
    /// The block of the system's unknowns `unknowns` (ascending) whose upper-triangle entries
    /// are `pairs` (in the block's numbering), its values from `offset` on.
    fn new(unknowns: Vec<usize>, pairs: &[Pair<usize, usize>], offset: usize) -> Result<Self> {
        let size = unknowns.len();
        let (symbolic, _) = SymbolicSparseColMat::try_new_from_indices(size, size, pairs)
            .map_err(|e| Error::NoSolution(format!("KKT pattern: {e:?}")))?;
        let cholesky = factorize_symbolic_cholesky(
            symbolic.as_ref(),
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| Error::NoSolution(format!("KKT ordering: {e:?}")))?;
        let scratch = cholesky
            .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default())
            .or(cholesky.solve_in_place_scratch::<f64>(1, Par::Seq));
        let memory = MemBuffer::try_new(scratch)
            .map_err(|_| Error::NoSolution("KKT factorisation: out of memory".into()))?;
        Ok(Self {
            factor_values: vec![0.0; cholesky.len_val()],
            rhs: vec![0.0; size],
            unknowns,
            symbolic,
            offset,
            cholesky,
            memory,
        })
    }

    /// Position of the entry `pair` (block numbering) among the system's values: its place
    /// among the block's sorted, merged values, after the blocks before it.
    fn position(&self, pair: &Pair<usize, usize>) -> usize {
        let (start, end) = (
            self.symbolic.col_ptr()[pair.col],
            self.symbolic.col_ptr()[pair.col + 1],
        );
        let rows = &self.symbolic.row_idx()[start..end];
        self.offset + start + rows.partition_point(|&r| r < pair.row)
    }

    /// Factorises the block with its values from `values` (the system's); the numbers of
    /// positive and negative pivots, or `None` when the factorisation fails.
    fn factor(&mut self, values: &[f64]) -> Option<(usize, usize)> {
        let values = &values[self.offset..self.offset + self.symbolic.row_idx().len()];
        let matrix = SparseColMatRef::new(self.symbolic.as_ref(), values);
        self.cholesky
            .factorize_numeric_ldlt(
                &mut self.factor_values,
                matrix,
                Side::Upper,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.memory),
                Default::default(),
            )
            .ok()?;
        Some(self.inertia())
    }

    /// The numbers of positive and negative pivots D of the last factorisation.
    fn inertia(&self) -> (usize, usize) {
        let values = &self.factor_values;
        let (mut positive, mut negative) = (0, 0);
        let mut count = |d: f64| {
            positive += usize::from(d > 0.0);
            negative += usize::from(d < 0.0);
        };
        match self.cholesky.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                for &p in &s.col_ptr()[..s.nrows()] {
                    count(values[p]);
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let (begin, end) = (s.supernode_begin(), s.supernode_end());
                let offsets = s.col_ptr_for_val();
                for k in 0..s.n_supernodes() {
                    let columns = end[k] - begin[k];
                    let rows = (offsets[k + 1] - offsets[k]) / columns;
                    for c in 0..columns {
                        count(values[offsets[k] + c * rows + c]);
                    }
                }
            }
        }
        (positive, negative)
    }

    /// Solves the last factorised block for its part of `rhs` (the system's), into
    /// `self.rhs`.
    fn solve(&mut self, rhs: &[f64]) {
        for (x, &u) in self.rhs.iter_mut().zip(&self.unknowns) {
            *x = rhs[u];
        }
        let ldlt = LdltRef::new(&self.cholesky, &self.factor_values);
        let len = self.rhs.len();
        ldlt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs, len, 1),
            Par::Seq,
            MemStack::new(&mut self.memory),
        );
    }
}

impl KktSystem {
    /// Builds the system of `key`'s pattern: its blocks (each with its AMD ordering and
    /// symbolic factorisation) and the slots of its entries.
    fn with_key(key: PatternKey) -> Result<Self> {
        let (n, free, m, jacobian_pattern) = (key.variables, &key.free, key.rows, &key.jacobian);
        let mut column_of = vec![usize::MAX; n];
        for (k, &i) in free.iter().enumerate() {
            column_of[i] = k;
        }
        let nf = free.len();
        let size = nf + m;
        let mut pairs: Vec<Pair<usize, usize>> = (0..nf).map(|k| Pair { row: k, col: k }).collect();
        let width = key.width;
        let mut hessian_sources = Vec::new();
        for j in 0..key.points {
            for (e, &(a, b)) in key.hessian.iter().enumerate() {
                let (ca, cb) = (column_of[j * width + a], column_of[j * width + b]);
                if ca != usize::MAX && cb != usize::MAX {
                    pairs.push(Pair {
                        row: ca.min(cb),
                        col: ca.max(cb),
                    });
                    hessian_sources.push((j, e));
                }
            }
        }
        let mut jacobian_sources = Vec::new();
        for (index, &(row, column)) in jacobian_pattern.iter().enumerate() {
            if column_of[column] != usize::MAX {
                pairs.push(Pair {
                    row: column_of[column],
                    col: nf + row,
                });
                jacobian_sources.push(index);
            }
        }
        pairs.extend((nf..size).map(|k| Pair { row: k, col: k }));
        // The blocks, and every unknown's block and place in it.
        let parts = independent_parts(size, pairs.iter().map(|p| (p.row, p.col)));
        let mut place = vec![(0, 0); size];
        for (k, part) in parts.iter().enumerate() {
            for (local, &u) in part.iter().enumerate() {
                place[u] = (k, local);
            }
        }
        let local = |pair: &Pair<usize, usize>| {
            let ((k, row), (_, col)) = (place[pair.row], place[pair.col]);
            (k, Pair { row, col })
        };
        let mut block_pairs = vec![Vec::new(); parts.len()];
        for pair in &pairs {
            let (k, pair) = local(pair);
            block_pairs[k].push(pair);
        }
        let mut blocks: Vec<Block> = Vec::with_capacity(parts.len());
        let mut offset = 0;
        for (unknowns, pairs) in parts.into_iter().zip(&block_pairs) {
            let block = Block::new(unknowns, pairs, offset)?;
            offset += block.symbolic.row_idx().len();
            blocks.push(block);
        }
        // Each entry's place among the sorted, merged values of its block's column.
        let mut positions = pairs.iter().map(|pair| {
            let (k, pair) = local(pair);
            blocks[k].position(&pair)
        });
        let slots = Slots {
            diagonal: positions.by_ref().take(nf).collect(),
            hessian: hessian_sources
                .into_iter()
                .zip(positions.by_ref())
                .map(|((j, e), p)| (j, e, p))
                .collect(),
            jacobian: jacobian_sources
                .into_iter()
                .zip(positions.by_ref())
                .collect(),
            rows: positions.collect(),
        };
        Ok(Self {
            key,
            column_of,
            slots,
            values: vec![0.0; offset],
            blocks,
            factored: false,
        })
    }

    /// Number of unknowns: free variables, then constraint rows.
    pub(super) fn size(&self) -> usize {
        self.slots.diagonal.len() + self.slots.rows.len()
    }

    /// The column of variable `i`, or `None` when it is fixed.
    pub(super) fn column(&self, i: usize) -> Option<usize> {
        let c = self.column_of[i];
        (c != usize::MAX).then_some(c)
    }

    /// Factorises the matrix with the diagonal `diagonal` (per free variable, in system order),
    /// the curvature `hessian` (`None`: none), the scaled Jacobian values `jacobian` (pattern
    /// order) and the dual regularisation δ_c; whether the inertia is (n_free, m, 0). A zero
    /// pivot counts as the wrong inertia.
    pub(super) fn factor(
        &mut self,
        diagonal: &[f64],
        hessian: Option<&HessianBlocks>,
        jacobian: &[f64],
        dual_regularization: f64,
    ) -> Result<bool> {
        let slots = &self.slots;
        let values = &mut self.values;
        values.fill(0.0);
        for (&p, &d) in slots.diagonal.iter().zip(diagonal) {
            values[p] += d;
        }
        if let Some(h) = hessian {
            for &(j, e, p) in &slots.hessian {
                values[p] += h.values[j][e];
            }
        }
        for &(index, p) in &slots.jacobian {
            values[p] += jacobian[index];
        }
        for &p in &slots.rows {
            values[p] -= dual_regularization;
        }
        self.factored = false;
        let values = &self.values;
        let inertias: Vec<Option<(usize, usize)>> = match &mut self.blocks[..] {
            [block] => vec![block.factor(values)],
            blocks => blocks.par_iter_mut().map(|b| b.factor(values)).collect(),
        };
        let Some(inertias) = inertias.into_iter().collect::<Option<Vec<_>>>() else {
            return Ok(false);
        };
        self.factored = true;
        let (positive, negative) = inertias
            .into_iter()
            .fold((0, 0), |(p, n), (bp, bn)| (p + bp, n + bn));
        Ok(positive == self.slots.diagonal.len() && negative == self.slots.rows.len())
    }

    /// Solves the last factorised system in place (`rhs`: free variables, then rows).
    pub(super) fn solve(&mut self, rhs: &mut [f64]) -> Result<()> {
        if !self.factored || rhs.len() != self.size() {
            return Err(Error::NoSolution(
                "KKT solve without a factorisation".into(),
            ));
        }
        match &mut self.blocks[..] {
            [block] => block.solve(rhs),
            blocks => blocks.par_iter_mut().for_each(|b| b.solve(rhs)),
        }
        for block in &self.blocks {
            for (&u, &x) in block.unknowns.iter().zip(&block.rhs) {
                rhs[u] = x;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min x² − ½y² subject to x + y = 1 (the indefinite Hessian diag(2, −1) is positive
    /// along the constraint): the KKT matrix has inertia (2, 1, 0), and its solution is
    /// (−1, 2) with multiplier 2. With y's curvature −3 instead, the reduced Hessian
    /// 2 − 3 < 0 and the inertia is wrong.
    #[test]
    fn factors_with_the_inertia_and_solves() {
        let hessian = HessianBlocks::with_pattern(2, &[], 1);
        let mut kkt = Workspace::default()
            .kkt(2, &[0, 1], 1, &[(0, 0), (0, 1)], &hessian)
            .unwrap();
        assert!(kkt.factor(&[2.0, -1.0], None, &[1.0, 1.0], 0.0).unwrap());
        let mut rhs = vec![0.0, 0.0, 1.0];
        kkt.solve(&mut rhs).unwrap();
        assert!((rhs[0] + 1.0).abs() < 1e-12 && (rhs[1] - 2.0).abs() < 1e-12);
        assert!((rhs[2] - 2.0).abs() < 1e-12, "{rhs:?}");
        assert!(!kkt.factor(&[2.0, -3.0], None, &[1.0, 1.0], 0.0).unwrap());
    }

    /// Two copies of the problem above on (x0, y0) and (x1, y1), with the rows
    /// x0 + y0 = 1 and x1 + y1 = 3: two blocks, factorised apart, whose inertias add up and
    /// whose solutions are put back in the system's order — (−1, 2) and (−3, 6) with
    /// multipliers 2 and 6; the wrong inertia of one block is the system's.
    #[test]
    fn independent_blocks_factor_and_solve_apart() {
        let hessian = HessianBlocks::with_pattern(4, &[], 1);
        let pattern = [(0, 0), (0, 1), (1, 2), (1, 3)];
        let mut kkt = Workspace::default()
            .kkt(4, &[0, 1, 2, 3], 2, &pattern, &hessian)
            .unwrap();
        assert_eq!(kkt.blocks.len(), 2);
        let diagonal = [2.0, -1.0, 2.0, -1.0];
        assert!(kkt.factor(&diagonal, None, &[1.0; 4], 0.0).unwrap());
        let mut rhs = vec![0.0, 0.0, 0.0, 0.0, 1.0, 3.0];
        kkt.solve(&mut rhs).unwrap();
        let expected = [-1.0, 2.0, -3.0, 6.0, 2.0, 6.0];
        for (x, e) in rhs.iter().zip(expected) {
            assert!((x - e).abs() < 1e-12, "{rhs:?}");
        }
        assert!(!kkt
            .factor(&[2.0, -1.0, 2.0, -3.0], None, &[1.0; 4], 0.0)
            .unwrap());
    }

    /// A kept system is handed back for the same pattern (its buffers, not a rebuilt copy),
    /// needs a new factorisation, and then solves as the first did, bit for bit; another
    /// pattern gets a new system.
    #[test]
    fn the_workspace_hands_back_a_system_for_its_pattern_only() {
        let hessian = HessianBlocks::with_pattern(2, &[], 1);
        let solve = |kkt: &mut KktSystem| {
            assert!(kkt.factor(&[2.0, -1.0], None, &[1.0, 1.0], 0.0).unwrap());
            let mut rhs = vec![0.0, 0.0, 1.0];
            kkt.solve(&mut rhs).unwrap();
            rhs
        };
        let mut workspace = Workspace::default();
        let pattern = [(0, 0), (0, 1)];
        let mut first = workspace.kkt(2, &[0, 1], 1, &pattern, &hessian).unwrap();
        let solution = solve(&mut first);
        let buffer = first.blocks[0].factor_values.as_ptr();
        workspace.keep(first);
        let mut kept = workspace.kkt(2, &[0, 1], 1, &pattern, &hessian).unwrap();
        assert_eq!(kept.blocks[0].factor_values.as_ptr(), buffer);
        assert!(kept.solve(&mut [0.0; 3]).is_err());
        assert_eq!(solve(&mut kept), solution);
        workspace.keep(kept);
        let other = workspace.kkt(2, &[0], 1, &pattern, &hessian).unwrap();
        assert_eq!(other.size(), 2);
    }
}
