//! The variable and constraint-row layout that every Clarabel program of the allocator
//! writes (A y + s = b), the primary, the degraded and the margin program alike.
//!
//! Variables: y_i = (t1·F_i, t2·F_i, n·F_i) per contact (see [`cone::tangents`]), then a
//! program's own (the degraded program's six wrench errors, the margin program's m).
//! Rows, for n contacts and `extra` rows of the program's own:
//!
//! | rows | cone |
//! |------|------|
//! | 0..6: G F = w (force, moment) | zero |
//! | 6 + 2i, 7 + 2i: n·F_i ≥ f_min, n·F_i ≤ f_max; then the `extra` rows | nonnegative (2n + extra) |
//! | 6 + 2n + extra + 3i .. +3: (μ s n·F_i, t1·F_i, t2·F_i) | second-order (3) per contact |
//! | 6 + 5n + extra + 6i .. +6: ±(Jᵢᵀ Fᵢ)_k ≤ τ_max,k ([`cone::torque_rows`]) | nonnegative (6n) |
//!
//! Each contact has [`PER_CONTACT`] entries of A, in its columns y_t1, y_t2 (equality
//! rows, cone row 1 or 2, torque rows) and y_n (equality rows, limit rows, cone row 0,
//! torque rows); a swing contact keeps them with zero values and constant interior
//! slacks, so that the pattern depends on nothing but n.

use crate::cone;
use clarabel::solver::SupportedConeT;
use helicoid::{Contact, ContactSet, Forces};
use nalgebra::{Matrix3, Vector3};

/// Entries of A per contact: each tangential column has the 6 equality rows, its cone
/// row and the 6 torque rows ([`TANGENT_COLUMN`]), the normal column the 6 equality
/// rows, the 2 limit rows, the cone's first row and the 6 torque rows (15).
pub(crate) const PER_CONTACT: usize = 41;

/// Entries of one tangential column of a contact (see [`PER_CONTACT`]).
pub(crate) const TANGENT_COLUMN: usize = 13;

/// Offsets in a contact's [`PER_CONTACT`] entries of A of the three columns' first
/// torque entry.
pub(crate) const TORQUE_ENTRIES: [usize; 3] = [7, TANGENT_COLUMN + 7, 2 * TANGENT_COLUMN + 9];

/// The rows of one program over `n` contacts with `extra` nonnegative rows of its own
/// after the limit rows (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    /// Contacts.
    n: usize,
    /// The program's own rows after the limit rows.
    extra: usize,
}

impl Layout {
    /// The layout of `n` contacts and `extra` rows of the program's own.
    pub(crate) const fn new(n: usize, extra: usize) -> Layout {
        Layout { n, extra }
    }

    /// Contact `i`'s lower-limit row (its upper limit is the next).
    pub(crate) const fn limit_row(self, i: usize) -> usize {
        6 + 2 * i
    }

    /// The first of the program's own rows.
    pub(crate) const fn extra_row(self) -> usize {
        6 + 2 * self.n
    }

    /// The first of contact `i`'s three cone rows.
    pub(crate) const fn cone_row(self, i: usize) -> usize {
        6 + 2 * self.n + self.extra + 3 * i
    }

    /// The first of contact `i`'s [`cone::TORQUE_ROWS`] torque rows.
    pub(crate) const fn torque_row(self, i: usize) -> usize {
        6 + 5 * self.n + self.extra + cone::TORQUE_ROWS * i
    }

    /// Rows of A.
    pub(crate) const fn rows(self) -> usize {
        6 + 5 * self.n + self.extra + cone::TORQUE_ROWS * self.n
    }

    /// The column-compressed pattern (colptr, rowval) of the contacts' columns,
    /// [`PER_CONTACT`] entries each; a program appends its own columns.
    pub(crate) fn pattern(self) -> (Vec<usize>, Vec<usize>) {
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        for i in 0..self.n {
            let base = self.cone_row(i);
            let torque = self.torque_row(i)..self.torque_row(i) + cone::TORQUE_ROWS;
            for k in 1..3 {
                rowval.extend_from_slice(&[0, 1, 2, 3, 4, 5, base + k]);
                rowval.extend(torque.clone());
                colptr.push(rowval.len());
            }
            let limit = self.limit_row(i);
            rowval.extend_from_slice(&[0, 1, 2, 3, 4, 5, limit, limit + 1, base]);
            rowval.extend(torque);
            colptr.push(rowval.len());
        }
        (colptr, rowval)
    }

    /// The cones of the rows, in order.
    pub(crate) fn cones(self) -> Vec<SupportedConeT<f64>> {
        let mut c = vec![
            SupportedConeT::ZeroConeT(6),
            SupportedConeT::NonnegativeConeT(2 * self.n + self.extra),
        ];
        c.extend((0..self.n).map(|_| SupportedConeT::SecondOrderConeT(3)));
        c.push(SupportedConeT::NonnegativeConeT(cone::TORQUE_ROWS * self.n));
        c
    }

    /// Contact `i`'s [`PER_CONTACT`] entries of A (the contacts' columns come first).
    pub(crate) fn contact_entries(a: &mut [f64], i: usize) -> &mut [f64] {
        &mut a[PER_CONTACT * i..PER_CONTACT * (i + 1)]
    }

    /// Contact `i` in swing (or absent): its entries of A `col` zero, its limit, cone and
    /// torque slacks held at a constant interior point in b.
    pub(crate) fn write_swing(self, i: usize, col: &mut [f64], b: &mut [f64]) {
        col.iter_mut().for_each(|v| *v = 0.0);
        let limit = self.limit_row(i);
        b[limit] = 1.0;
        b[limit + 1] = 1.0;
        let base = self.cone_row(i);
        b[base] = 1.0;
        b[base + 1] = 0.0;
        b[base + 2] = 0.0;
        let t = self.torque_row(i);
        b[t..t + cone::TORQUE_ROWS].iter_mut().for_each(|v| *v = 1.0);
    }

    /// Stance contact `i`, `c`, with lower normal-force limit `normal_min`, the forces
    /// scaled by 1/`scale` (y = Rᵀ F / scale): writes its entries of A `col` (G R, the
    /// cone, the limits, the joint torques) and its rows of b (limits and torque limits
    /// divided by `scale`, cone rows zero; inactive torque rows b = 1 without a leg).
    /// Returns the frame R = (t1, t2, n) of its variables.
    pub(crate) fn write_stance(
        self,
        i: usize,
        c: &Contact,
        normal_min: f64,
        scale: f64,
        col: &mut [f64],
        b: &mut [f64],
    ) -> [Vector3<f64>; 3] {
        let (r, normal) = (c.position, c.normal);
        let (t1, t2) = cone::tangents(&normal);
        for (j, t) in [t1, t2, normal].iter().enumerate() {
            // Equality rows: column j of G R, (t, r × t).
            let e = &mut col[TANGENT_COLUMN * j..TANGENT_COLUMN * j + 6];
            e[..3].copy_from_slice(t.as_slice());
            e[3..].copy_from_slice(r.cross(t).as_slice());
        }
        // Cone: s = (μ s y_n, y_t1, y_t2) ∈ SOC (rows 1 and 2 on the tangents); limits
        // on y_n: s = y_n − f_min ≥ 0 and s = f_max − y_n ≥ 0.
        let nc = 2 * TANGENT_COLUMN;
        col[6] = -1.0;
        col[TANGENT_COLUMN + 6] = -1.0;
        col[nc + 6] = -1.0;
        col[nc + 7] = 1.0;
        col[nc + 8] = -c.usable_mu();
        let limit = self.limit_row(i);
        b[limit] = -normal_min / scale;
        b[limit + 1] = c.normal_max / scale;
        let base = self.cone_row(i);
        b[base..base + 3].iter_mut().for_each(|v| *v = 0.0);
        // Joint torques: |(J e_k)ᵀ R y| ≤ τ_max,k / scale (inactive rows without a leg).
        let (mut ta, mut tb) = ([[0.0; 3]; cone::TORQUE_ROWS], [0.0; cone::TORQUE_ROWS]);
        cone::torque_rows(
            c.leg.as_ref(),
            &Matrix3::from_columns(&[t1, t2, normal]),
            &mut ta,
            &mut tb,
        );
        for (j, start) in TORQUE_ENTRIES.iter().enumerate() {
            for (k, row) in ta.iter().enumerate() {
                col[start + k] = row[j];
            }
        }
        let tb_scale = if c.leg.is_some() { scale } else { 1.0 };
        let t = self.torque_row(i);
        for (dst, src) in b[t..t + cone::TORQUE_ROWS].iter_mut().zip(&tb) {
            *dst = src / tb_scale;
        }
        [t1, t2, normal]
    }

    /// The forces F = scale · R y of a solution or iterate `x`, indexed like `contacts`
    /// (zero for swing contacts and beyond the layout's contacts), N.
    pub(crate) fn read_forces<const N: usize>(
        self,
        contacts: &ContactSet<N>,
        x: &[f64],
        scale: f64,
        out: &mut Forces<N>,
    ) {
        for (i, f) in out.iter_mut().enumerate() {
            *f = match contacts.get(i).filter(|c| i < self.n && c.in_contact) {
                Some(c) => {
                    let (t1, t2) = cone::tangents(&c.normal);
                    (t1 * x[3 * i] + t2 * x[3 * i + 1] + c.normal * x[3 * i + 2]) * scale
                }
                None => Vector3::zeros(),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pattern has the layout's rows: sorted within each column, the torque entries at
    /// [`TORQUE_ENTRIES`] on the contact's torque rows, the limit and cone rows where the
    /// layout says, every row below [`Layout::rows`].
    #[test]
    fn pattern_matches_the_layout() {
        for (n, extra) in [(1, 0), (3, 2), (6, 0), (8, 2)] {
            let l = Layout::new(n, extra);
            let (colptr, rowval) = l.pattern();
            assert_eq!(colptr.len(), 3 * n + 1);
            assert_eq!(rowval.len(), PER_CONTACT * n);
            assert!(rowval.iter().all(|&r| r < l.rows()));
            for c in 0..3 * n {
                assert!(rowval[colptr[c]..colptr[c + 1]].windows(2).all(|w| w[0] < w[1]));
            }
            for i in 0..n {
                let torque: Vec<usize> = (l.torque_row(i)..l.torque_row(i) + cone::TORQUE_ROWS).collect();
                for (j, start) in TORQUE_ENTRIES.iter().enumerate() {
                    // A column's torque entries are its last ones.
                    assert_eq!(PER_CONTACT * i + start, colptr[3 * i + j + 1] - cone::TORQUE_ROWS);
                    let e = &rowval[PER_CONTACT * i + start..PER_CONTACT * i + start + cone::TORQUE_ROWS];
                    assert_eq!(e, &torque[..]);
                }
                let normal = &rowval[colptr[3 * i + 2]..colptr[3 * i + 3]];
                assert_eq!(&normal[6..9], &[l.limit_row(i), l.limit_row(i) + 1, l.cone_row(i)]);
            }
            let sizes: usize = l
                .cones()
                .iter()
                .map(|c| match c {
                    SupportedConeT::ZeroConeT(k)
                    | SupportedConeT::NonnegativeConeT(k)
                    | SupportedConeT::SecondOrderConeT(k) => *k,
                    _ => unreachable!(),
                })
                .sum();
            assert_eq!(sizes, l.rows());
            assert_eq!(l.cone_row(0), l.extra_row() + extra);
        }
    }
}
