//! The independent parts of a conic program ([`crate::numerics::components`]): sets of
//! variables and rows that no row, cone or objective term links to the rest. A program whose
//! objective is a sum of separate terms and whose constraints fall into such sets is the sum
//! of smaller programs — its optimum is theirs, put side by side — so they can be solved
//! apart and at the same time. A whole-body model's legs are two such parts: no muscle spans a
//! coordinate of both, and the effort is a sum over muscles. Coupled terms (a min–max
//! objective's peak variable, a power cone) keep what they couple in one part.

use crate::numerics::components::independent_parts;
use crate::ocp::transcription::program::{Cone, ConicProgram, SparseColumns};

/// Variables and rows of a program that nothing links to the rest, ascending.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Part {
    /// Columns of the program.
    pub variables: Vec<usize>,
    /// Rows of A (and of b and the cones).
    pub rows: Vec<usize>,
}

/// The rows of every cone, in row order.
fn cone_rows(cones: &[Cone]) -> Vec<std::ops::Range<usize>> {
    let mut start = 0;
    let mut ranges = Vec::new();
    for cone in cones {
        let rows = match *cone {
            Cone::Zero(n) | Cone::Nonnegative(n) => n,
            Cone::Power(_) => 3,
        };
        ranges.push(start..start + rows);
        start += rows;
    }
    ranges
}

impl ConicProgram {
    /// The program's independent parts ([`independent_parts`]) of the graph whose nodes are
    /// the variables and the rows, and whose edges are A's entries, P's entries and the rows
    /// of one power cone: each component with at least a tenth of the nodes a part of its own,
    /// the others together; the whole program unless two components are that large.
    pub fn independent_parts(&self) -> Vec<Part> {
        let n = self.a.ncols;
        let mut edges = Vec::with_capacity(self.a.rowval.len() + self.p.rowval.len());
        for column in 0..n {
            let entries = self.p.colptr[column]..self.p.colptr[column + 1];
            edges.extend(self.p.rowval[entries].iter().map(|&row| (row, column)));
            let entries = self.a.colptr[column]..self.a.colptr[column + 1];
            edges.extend(self.a.rowval[entries].iter().map(|&row| (column, n + row)));
        }
        for (cone, rows) in self.cones.iter().zip(cone_rows(&self.cones)) {
            if let Cone::Power(_) = cone {
                edges.extend(rows.clone().skip(1).map(|row| (n + rows.start, n + row)));
            }
        }
        independent_parts(n + self.a.nrows, edges)
            .into_iter()
            .map(|nodes| {
                let split = nodes.partition_point(|&node| node < n);
                Part {
                    variables: nodes[..split].to_vec(),
                    rows: nodes[split..].iter().map(|&node| node - n).collect(),
                }
            })
            .collect()
    }

    /// The program of one part: its variables and rows, in their order, with the same
    /// objective scale and no constant (the whole program keeps it).
    pub fn part(&self, part: &Part) -> ConicProgram {
        let mut column_of = vec![usize::MAX; self.a.ncols];
        for (k, &v) in part.variables.iter().enumerate() {
            column_of[v] = k;
        }
        let mut row_of = vec![usize::MAX; self.a.nrows];
        for (k, &r) in part.rows.iter().enumerate() {
            row_of[r] = k;
        }
        let restrict = |matrix: &SparseColumns, nrows: usize, index_of: &[usize]| {
            let mut colptr = vec![0];
            let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
            for &v in &part.variables {
                for e in matrix.colptr[v]..matrix.colptr[v + 1] {
                    let row = index_of[matrix.rowval[e]];
                    if row != usize::MAX {
                        rowval.push(row);
                        nzval.push(matrix.nzval[e]);
                    }
                }
                colptr.push(rowval.len());
            }
            SparseColumns {
                nrows,
                ncols: part.variables.len(),
                colptr,
                rowval,
                nzval,
            }
        };
        let mut cones: Vec<Cone> = Vec::new();
        for (cone, rows) in self.cones.iter().zip(cone_rows(&self.cones)) {
            let count = rows.filter(|&r| row_of[r] != usize::MAX).count();
            match (*cone, cones.last_mut()) {
                (_, _) if count == 0 => {}
                (Cone::Zero(_), Some(Cone::Zero(n))) => *n += count,
                (Cone::Zero(_), _) => cones.push(Cone::Zero(count)),
                (Cone::Nonnegative(_), Some(Cone::Nonnegative(n))) => *n += count,
                (Cone::Nonnegative(_), _) => cones.push(Cone::Nonnegative(count)),
                (power @ Cone::Power(_), _) => cones.push(power),
            }
        }
        ConicProgram {
            p: restrict(&self.p, part.variables.len(), &column_of),
            q: part.variables.iter().map(|&v| self.q[v]).collect(),
            a: restrict(&self.a, part.rows.len(), &row_of),
            b: part.rows.iter().map(|&r| self.b[r]).collect(),
            cones,
            objective_scale: self.objective_scale,
            objective_constant: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ocp::transcription::program::Triplets;

    fn matrix(nrows: usize, ncols: usize, entries: &[(usize, usize, f64)]) -> SparseColumns {
        let mut t = Triplets::default();
        for &(r, c, v) in entries {
            t.push(r, c, v);
        }
        SparseColumns::from_triplets(nrows, ncols, &t)
    }

    /// Thirteen variables: x0–x3 linked by rows 0 and 2, x4–x7 by rows 1 and 3 (interleaved),
    /// x8–x12 each with a bound row (4–8); `extra` adds entries to A.
    fn program(p: &[(usize, usize, f64)], extra: &[(usize, usize, f64)]) -> ConicProgram {
        let mut entries = vec![
            (0, 0, 1.0),
            (0, 1, 1.0),
            (2, 2, 1.0),
            (2, 3, 1.0),
            (2, 1, 2.0),
            (1, 4, 1.0),
            (1, 5, 1.0),
            (3, 6, 1.0),
            (3, 7, 1.0),
            (3, 5, 3.0),
        ];
        entries.extend((8..13).map(|v| (v - 4, v, -1.0)));
        entries.extend_from_slice(extra);
        ConicProgram {
            p: matrix(13, 13, p),
            q: (0..13).map(|i| i as f64).collect(),
            a: matrix(9, 13, &entries),
            b: (1..10).map(|i| i as f64).collect(),
            cones: vec![Cone::Zero(2), Cone::Nonnegative(7)],
            objective_scale: 2.0,
            objective_constant: 7.0,
        }
    }

    /// The two blocks (6 of the 22 nodes each) are parts of their own, the five single
    /// variables with their rows (2/22 < 1/10 each) are gathered into a last part, and each
    /// part's program keeps its rows, cones and values in order; a P entry joining the blocks
    /// leaves one large component, and then the whole program is the only part.
    #[test]
    fn components_become_parts_and_a_part_keeps_its_rows_and_cones() {
        let diagonal: Vec<(usize, usize, f64)> = (0..13).map(|i| (i, i, 1.0)).collect();
        let separate = program(&diagonal, &[]);
        let parts = separate.independent_parts();
        assert_eq!(parts.len(), 3);
        assert_eq!(
            (&parts[0].variables[..], &parts[0].rows[..]),
            (&[0, 1, 2, 3][..], &[0, 2][..])
        );
        assert_eq!(
            (&parts[1].variables[..], &parts[1].rows[..]),
            (&[4, 5, 6, 7][..], &[1, 3][..])
        );
        assert_eq!(
            (&parts[2].variables[..], &parts[2].rows[..]),
            (&[8, 9, 10, 11, 12][..], &[4, 5, 6, 7, 8][..])
        );
        let second = separate.part(&parts[1]);
        assert_eq!(second.cones, [Cone::Zero(1), Cone::Nonnegative(1)]);
        assert_eq!(second.b, [2.0, 4.0]);
        assert_eq!(second.q, [4.0, 5.0, 6.0, 7.0]);
        assert_eq!(
            (second.objective_scale, second.objective_constant),
            (2.0, 0.0)
        );
        // Row 0 of the part (row 1) on x4, x5; row 1 (row 3) on x5, x6, x7.
        assert_eq!(second.a.colptr, [0, 1, 3, 4, 5]);
        assert_eq!(second.a.rowval, [0, 0, 1, 1, 1]);
        assert_eq!(second.a.nzval, [1.0, 1.0, 3.0, 1.0, 1.0]);
        assert_eq!(second.p.nzval, [1.0; 4]);
        let rest = separate.part(&parts[2]);
        assert_eq!(rest.cones, [Cone::Nonnegative(5)]);

        let whole = program(&[(3, 4, 1.0)], &[]).independent_parts();
        assert_eq!(whole.len(), 1);
        assert_eq!(whole[0].variables, (0..13).collect::<Vec<_>>());
        assert_eq!(whole[0].rows, (0..9).collect::<Vec<_>>());
    }
}
