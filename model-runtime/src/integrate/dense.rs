//! In-place dense LU (partial pivoting) and Cholesky factorizations.
//!
//! Hand-written because the integrators refactor the same-sized matrix many times per run:
//! nalgebra's `LU::new`/`Cholesky::new` consume their matrix and `LU` allocates its
//! permutation on every call, whereas these keep one buffer for the run's lifetime. They
//! also report the failing pivot, which the error messages pass on. Both are checked
//! against nalgebra in the tests.

use nalgebra::DMatrix;

/// `P A = L U`, stored in one column-major buffer.
pub(crate) struct Lu {
    n: usize,
    lu: DMatrix<f64>,
    piv: Vec<usize>,
}

impl Lu {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            lu: DMatrix::zeros(n, n),
            piv: vec![0; n],
        }
    }

    /// Lets `fill` write the matrix into the buffer, then factors it. On failure returns
    /// the column whose pivot is zero or not finite.
    pub(crate) fn factor_with(
        &mut self,
        fill: impl FnOnce(&mut DMatrix<f64>),
    ) -> Result<(), usize> {
        fill(&mut self.lu);
        let n = self.n;
        let a = self.lu.as_mut_slice();
        for k in 0..n {
            let mut p = k;
            let mut best = a[k + k * n].abs();
            for i in k + 1..n {
                let v = a[i + k * n].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            // `!(best > 0)` also rejects NaN.
            if !(best > 0.0 && best.is_finite()) {
                return Err(k);
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(k + j * n, p + j * n);
                }
            }
            let inv = 1.0 / a[k + k * n];
            for i in k + 1..n {
                a[i + k * n] *= inv;
            }
            for j in k + 1..n {
                let akj = a[k + j * n];
                if akj != 0.0 {
                    for i in k + 1..n {
                        a[i + j * n] -= a[i + k * n] * akj;
                    }
                }
            }
        }
        Ok(())
    }

    /// Overwrites `b` with `A⁻¹ b`.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let a = self.lu.as_slice();
        for k in 0..n {
            b.swap(k, self.piv[k]);
        }
        for k in 0..n {
            let bk = b[k];
            if bk != 0.0 {
                for i in k + 1..n {
                    b[i] -= a[i + k * n] * bk;
                }
            }
        }
        for k in (0..n).rev() {
            b[k] /= a[k + k * n];
            let bk = b[k];
            for (i, bi) in b.iter_mut().enumerate().take(k) {
                *bi -= a[i + k * n] * bk;
            }
        }
    }
}

/// Entry (i, j) of a matrix a system already holds (`SecondOrderSystem::mass_view`):
/// `data[map[i] * stride + map[j]]`, so that factoring reads it where it is instead of
/// from a copy.
pub struct MassView<'a> {
    pub data: &'a [f64],
    pub stride: usize,
    pub map: &'a [usize],
}

/// `A = L Lᵀ` for symmetric positive definite `A`; reads only the lower triangle.
pub(crate) struct Cholesky {
    n: usize,
    /// Rows and columns factored: those past it are the identity, coupled to nothing
    /// (their factor is the identity, which solving leaves out).
    active: usize,
    l: DMatrix<f64>,
    /// With a block structure, the factor is kept per block, packed; else in `l`.
    blocks: Option<Blocks>,
}

/// Diagonal blocks of the active coordinates that `A` never couples, each factored on
/// its own: the same operations on the same entries as the whole factorization (which
/// only adds and subtracts exact zeros between blocks), on a matrix of the block's size.
struct Blocks {
    /// Per block, its coordinates in increasing order.
    members: Vec<Vec<usize>>,
    /// Per block, where its column-major factor starts in `packed`.
    offsets: Vec<usize>,
    packed: Vec<f64>,
    /// Per entry of the blocks' lower triangles, in packed order: its place in `packed`
    /// and its row and column in the active numbering.
    lower: Vec<(usize, usize, usize)>,
    /// Where each entry of `packed` is in the data of the view last factored (the upper
    /// triangles' from the mirrored entry: never read, but one gather loop with no
    /// scatter index), and that view's stride and index map (a system's view is the
    /// same every step).
    view_src: Vec<usize>,
    view_key: Option<(usize, Vec<usize>)>,
    /// A block's right-hand side, for blocks past the fixed sizes.
    scratch: Vec<f64>,
}

impl Cholesky {
    pub(crate) fn new(n: usize) -> Self {
        Self::with_unit_tail(n, 0)
    }

    /// An `n × n` factorization whose last `tail` rows and columns the matrix promises to
    /// be the identity (see [`crate::integrate::SecondOrderSystem::unit_tail`]): only the
    /// leading block is factored and solved. Exactly what the whole factorization would
    /// compute: the tail's pivots are 1 and its couplings 0.
    pub(crate) fn with_unit_tail(n: usize, tail: usize) -> Self {
        Self {
            n,
            active: n - tail.min(n),
            l: DMatrix::zeros(n, n),
            blocks: None,
        }
    }

    /// [`Self::with_unit_tail`] with the leading coordinates' block labels (`labels[i]`
    /// for coordinate i; different labels never coupled, see
    /// [`crate::integrate::SecondOrderSystem::mass_blocks`]). Labels of the wrong length
    /// mean one block. Can then also factor from a [`MassView`].
    pub(crate) fn with_blocks(n: usize, tail: usize, labels: &[usize]) -> Self {
        let mut c = Self::with_unit_tail(n, tail);
        let active = c.active;
        let mut members: Vec<Vec<usize>> = Vec::new();
        let mut seen: Vec<usize> = Vec::new();
        for i in 0..active {
            let label = if labels.len() == active { labels[i] } else { 0 };
            match seen.iter().position(|&x| x == label) {
                Some(b) => members[b].push(i),
                None => {
                    seen.push(label);
                    members.push(vec![i]);
                }
            }
        }
        let mut offsets = Vec::with_capacity(members.len());
        let mut len = 0;
        for m in &members {
            offsets.push(len);
            len += m.len() * m.len();
        }
        let largest = members.iter().map(Vec::len).max().unwrap_or(0);
        let mut lower = Vec::new();
        for (m, &off) in members.iter().zip(&offsets) {
            let s = m.len();
            for (c, &j) in m.iter().enumerate() {
                for (r, &i) in m.iter().enumerate().skip(c) {
                    lower.push((off + c * s + r, i, j));
                }
            }
        }
        c.blocks = Some(Blocks {
            members,
            offsets,
            packed: vec![0.0; len],
            lower,
            view_src: Vec::new(),
            view_key: None,
            scratch: vec![0.0; largest],
        });
        c
    }

    /// Lets `fill` write the matrix, then factors it; on failure returns the column whose
    /// pivot is not positive (or not finite).
    pub(crate) fn factor_with(
        &mut self,
        fill: impl FnOnce(&mut DMatrix<f64>),
    ) -> Result<(), usize> {
        fill(&mut self.l);
        let (n, active) = (self.n, self.active);
        if let Some(b) = self.blocks.as_mut() {
            let l = self.l.as_slice();
            for &(dst, i, j) in &b.lower {
                b.packed[dst] = l[i + j * n];
            }
            return factor_blocks(b);
        }
        factor_in_place(self.l.as_mut_slice(), n, active)
    }

    /// Factors the matrix `view` shows over the active coordinates (lower triangle read,
    /// each entry once; the unit tail is implied).
    pub(crate) fn factor_view(&mut self, view: &MassView) -> Result<(), usize> {
        let (data, stride, map) = (view.data, view.stride, view.map);
        let (n, active) = (self.n, self.active);
        if map.len() < active {
            // A view that does not cover the active block: nothing to factor.
            return Err(map.len());
        }
        match self.blocks.as_mut() {
            Some(b) => {
                let key_matches = b
                    .view_key
                    .as_ref()
                    .is_some_and(|(s, m)| *s == stride && m.as_slice() == map);
                if !key_matches {
                    b.view_src.clear();
                    for m in &b.members {
                        for &j in m {
                            for &i in m {
                                let (r, c) = (i.max(j), i.min(j));
                                b.view_src.push(map[r] * stride + map[c]);
                            }
                        }
                    }
                    b.view_key = Some((stride, map.to_vec()));
                }
                for (x, &k) in b.packed.iter_mut().zip(&b.view_src) {
                    *x = data[k];
                }
                factor_blocks(b)
            }
            None => {
                let l = self.l.as_mut_slice();
                for (j, col) in l.chunks_exact_mut(n.max(1)).enumerate().take(active) {
                    for (i, x) in col.iter_mut().enumerate().take(active).skip(j) {
                        *x = data[map[i] * stride + map[j]];
                    }
                }
                factor_in_place(l, n, active)
            }
        }
    }

    /// Overwrites `b` with `A⁻¹ b`.
    pub(crate) fn solve(&mut self, b: &mut [f64]) {
        let (n, active) = (self.n, self.active);
        let Some(bl) = self.blocks.as_mut() else {
            solve_in_place(self.l.as_slice(), n, active, b);
            return;
        };
        for (m, &off) in bl.members.iter().zip(&bl.offsets) {
            let s = m.len();
            solve_block(&bl.packed[off..off + s * s], m, b, &mut bl.scratch);
        }
    }

    /// Overwrites every column of `m` with `A⁻¹` times it.
    pub(crate) fn solve_columns(&mut self, m: &mut DMatrix<f64>) {
        let n = self.n;
        if n == 0 {
            return;
        }
        for col in m.as_mut_slice().chunks_exact_mut(n) {
            self.solve(col);
        }
    }
}

/// Factors each block's lower triangle, gathered into `packed`; a failing pivot is named
/// in the active numbering.
fn factor_blocks(b: &mut Blocks) -> Result<(), usize> {
    for (m, &off) in b.members.iter().zip(&b.offsets) {
        let s = m.len();
        factor_sized(&mut b.packed[off..off + s * s], s).map_err(|k| m[k])?;
    }
    Ok(())
}

/// The square column-major `s × s` matrix `a` as an array of columns, when `s == S`.
fn square<const S: usize>(a: &[f64]) -> Option<&[[f64; S]; S]> {
    let (cols, rest) = a.as_chunks::<S>();
    if !rest.is_empty() {
        return None;
    }
    cols.try_into().ok()
}

fn square_mut<const S: usize>(a: &mut [f64]) -> Option<&mut [[f64; S]; S]> {
    let (cols, rest) = a.as_chunks_mut::<S>();
    if !rest.is_empty() {
        return None;
    }
    cols.try_into().ok()
}

/// The block sizes up to 16 have a factorization and a solve of their own, whose loops
/// the compiler unrolls (the arm's blocks at 1 to 8 modes per field are 1 to 9
/// coordinates); larger ones take the general loops. Both do the same operations in the
/// same order.
/// [`factor_in_place`] of a whole `s × s` block.
fn factor_sized(a: &mut [f64], s: usize) -> Result<(), usize> {
    macro_rules! go {
        ($($k:literal)*) => {
            match s {
                $($k => if let Some(sq) = square_mut::<$k>(a) {
                    return factor_fixed(sq);
                },)*
                _ => {}
            }
        };
    }
    go!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    factor_in_place(a, s, s)
}

/// [`factor_in_place`] at a size known at compile time: the same operations.
fn factor_fixed<const S: usize>(a: &mut [[f64; S]; S]) -> Result<(), usize> {
    for j in 0..S {
        factor_column(a, j)?;
    }
    Ok(())
}

/// Column j of [`factor_fixed`]: the updates by the columns before it, the pivot, the
/// scaling. Indexed (two columns of one array, and bounds the compiler knows), so that
/// the loops unroll at each size.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn factor_column<const S: usize>(a: &mut [[f64; S]; S], j: usize) -> Result<(), usize> {
    for k in 0..j {
        let ljk = a[k][j];
        if ljk != 0.0 {
            for i in j..S {
                a[j][i] -= a[k][i] * ljk;
            }
        }
    }
    let d = a[j][j];
    if !(d > 0.0 && d.is_finite()) {
        return Err(j);
    }
    let s = d.sqrt();
    a[j][j] = s;
    let inv = 1.0 / s;
    for i in j + 1..S {
        a[j][i] *= inv;
    }
    if !a[j][j + 1..].iter().all(|x| x.is_finite()) {
        return Err(j);
    }
    Ok(())
}

/// `b[m]` overwritten with the solution of `L Lᵀ x = b[m]`, `l` the block's factor
/// (`s × s`, `s = m.len()`).
fn solve_block(l: &[f64], m: &[usize], b: &mut [f64], scratch: &mut [f64]) {
    let s = m.len();
    macro_rules! go {
        ($($k:literal)*) => {
            match s {
                $($k => if let Some(sq) = square::<$k>(l) {
                    let mut x = [0.0; $k];
                    for (x, &i) in x.iter_mut().zip(m) {
                        *x = b[i];
                    }
                    solve_fixed(sq, &mut x);
                    for (x, &i) in x.iter().zip(m) {
                        b[i] = *x;
                    }
                    return;
                },)*
                _ => {}
            }
        };
    }
    go!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    let x = &mut scratch[..s];
    for (x, &i) in x.iter_mut().zip(m) {
        *x = b[i];
    }
    solve_in_place(l, s, s, x);
    for (x, &i) in x.iter().zip(m) {
        b[i] = *x;
    }
}

/// [`solve_in_place`] at a size known at compile time: the same operations.
fn solve_fixed<const S: usize>(l: &[[f64; S]; S], b: &mut [f64; S]) {
    for j in 0..S {
        b[j] /= l[j][j];
        let bj = b[j];
        for i in j + 1..S {
            b[i] -= l[j][i] * bj;
        }
    }
    for j in (0..S).rev() {
        let mut s = b[j];
        for i in j + 1..S {
            s -= l[j][i] * b[i];
        }
        b[j] = s / l[j][j];
    }
}

/// Cholesky in place of the leading `active` rows and columns of the column-major `n × n`
/// matrix `a` (lower triangle). Right-looking by columns, over slices of the active rows,
/// so the inner loops carry no index checks.
fn factor_in_place(a: &mut [f64], n: usize, active: usize) -> Result<(), usize> {
    if n == 0 {
        return Ok(());
    }
    for j in 0..active {
        let (left, right) = a.split_at_mut(j * n);
        let col = &mut right[j..active];
        for k in 0..j {
            let ck = &left[k * n + j..k * n + active];
            let ljk = ck[0];
            if ljk != 0.0 {
                for (x, y) in col.iter_mut().zip(ck) {
                    *x -= y * ljk;
                }
            }
        }
        let d = col[0];
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let s = d.sqrt();
        col[0] = s;
        let inv = 1.0 / s;
        for x in &mut col[1..] {
            *x *= inv;
        }
        if !col[1..].iter().all(|x| x.is_finite()) {
            return Err(j);
        }
    }
    Ok(())
}

/// `b[..active]` overwritten with the solution of `L Lᵀ x = b` (`l` as [`factor_in_place`]
/// left it).
fn solve_in_place(l: &[f64], n: usize, active: usize, b: &mut [f64]) {
    let b = &mut b[..active];
    for j in 0..active {
        let col = &l[j * n + j..j * n + active];
        let (head, tail) = b.split_at_mut(j + 1);
        head[j] /= col[0];
        let bj = head[j];
        for (x, y) in tail.iter_mut().zip(&col[1..]) {
            *x -= y * bj;
        }
    }
    for j in (0..active).rev() {
        let col = &l[j * n + j..j * n + active];
        let (head, tail) = b.split_at_mut(j + 1);
        let mut s = head[j];
        for (y, x) in col[1..].iter().zip(tail.iter()) {
            s -= y * x;
        }
        head[j] = s / col[0];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `chol` factored from `a` (copied in), and `b` solved with it.
    fn factor_and_solve(chol: &mut Cholesky, a: &DMatrix<f64>, b: &[f64]) -> Vec<f64> {
        chol.factor_with(|m| m.copy_from(a)).unwrap();
        let mut x = b.to_vec();
        chol.solve(&mut x);
        x
    }

    /// The leading `map.len()` rows and columns of `a`, row-major at `stride`, coordinate
    /// i stored at `map[i]`; NaN elsewhere, so that a read outside the map shows.
    fn row_major_at(a: &DMatrix<f64>, map: &[usize], stride: usize) -> Vec<f64> {
        let mut data = vec![f64::NAN; stride * stride];
        for (i, &mi) in map.iter().enumerate() {
            for (j, &mj) in map.iter().enumerate() {
                data[mi * stride + mj] = a[(i, j)];
            }
        }
        data
    }

    fn test_matrix(n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |i, j| {
            let x = (i * 7 + j * 3) as f64;
            (x * 0.37).sin() + if i == j { 0.1 } else { 0.0 }
        })
    }

    #[test]
    fn lu_matches_nalgebra() {
        let n = 7;
        let a = test_matrix(n);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos()).collect();
        let mut lu = Lu::new(n);
        lu.factor_with(|m| m.copy_from(&a)).unwrap();
        let mut x = b.clone();
        lu.solve(&mut x);
        let reference = a
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_vec(b.clone()))
            .unwrap();
        for i in 0..n {
            assert!((x[i] - reference[i]).abs() < 1e-12 * (1.0 + reference[i].abs()));
        }
        // And it really solves A x = b.
        let r = &a * nalgebra::DVector::from_vec(x) - nalgebra::DVector::from_vec(b);
        assert!(r.amax() < 1e-12);
    }

    #[test]
    fn lu_reports_singular_column() {
        let mut lu = Lu::new(3);
        let err = lu
            .factor_with(|m| {
                m.copy_from(&DMatrix::from_row_slice(
                    3,
                    3,
                    &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0],
                ))
            })
            .unwrap_err();
        assert_eq!(err, 1);
        assert!(lu.factor_with(|m| m[(0, 0)] = f64::NAN).is_err());
    }

    #[test]
    fn cholesky_matches_nalgebra_and_rejects_indefinite() {
        let n = 6;
        let g = test_matrix(n);
        let a = &g * g.transpose() + DMatrix::identity(n, n);
        let mut ch = Cholesky::new(n);
        ch.factor_with(|m| m.copy_from(&a)).unwrap();
        let mut x: Vec<f64> = (0..n).map(|i| i as f64 - 2.5).collect();
        let b = nalgebra::DVector::from_vec(x.clone());
        ch.solve(&mut x);
        let reference = a.clone().cholesky().unwrap().solve(&b);
        for i in 0..n {
            assert!((x[i] - reference[i]).abs() < 1e-12 * (1.0 + reference[i].abs()));
        }
        let mut indefinite = a.clone();
        indefinite[(3, 3)] = -10.0;
        assert_eq!(ch.factor_with(|m| m.copy_from(&indefinite)), Err(3));
    }

    /// Blocks that M never couples, interleaved (0, 2, 3 | 1, 4 | 5) and behind a unit
    /// tail: factoring them apart, from the matrix or from a view through an index map,
    /// gives the whole factorization's solution bit for bit.
    #[test]
    fn block_factorization_equals_the_whole_bit_for_bit() {
        let (n, tail) = (8, 2);
        let labels = [0, 1, 0, 0, 1, 5];
        let g = test_matrix(n);
        let mut a = &g * g.transpose() + DMatrix::identity(n, n);
        for i in 0..n {
            for j in 0..n {
                let coupled = i < 6 && j < 6 && labels[i] == labels[j];
                if i != j && !coupled {
                    a[(i, j)] = 0.0;
                }
            }
        }
        for i in 6..n {
            a[(i, i)] = 1.0;
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let x = factor_and_solve(&mut Cholesky::with_unit_tail(n, tail), &a, &b);
        let mut blocks = Cholesky::with_blocks(n, tail, &labels);
        let y = factor_and_solve(&mut blocks, &a, &b);
        assert_eq!(x, y);
        // The same matrix row-major, its coordinates stored in reverse order.
        let map: Vec<usize> = (0..6).map(|i| 5 - i).collect();
        let data = row_major_at(&a, &map, 6);
        let view = MassView {
            data: &data,
            stride: 6,
            map: &map,
        };
        let mut viewed = Cholesky::with_blocks(n, tail, &labels);
        viewed.factor_view(&view).unwrap();
        let mut z = b.clone();
        viewed.solve(&mut z);
        assert_eq!(x, z);
        // A failing pivot is named in the whole matrix's numbering.
        let mut bad = a.clone();
        bad[(4, 4)] = -1.0;
        assert_eq!(blocks.factor_with(|m| m.copy_from(&bad)), Err(4));
    }
    /// Random SPD matrices with a random block structure (random labels, so blocks
    /// interleave), random sizes and unit tails: the block factorization, from the matrix
    /// and from a row-major view through a random index map, solves bit for bit as the
    /// whole one does, and the solution is nalgebra's own Cholesky solution to 1e-10.
    #[test]
    fn block_factorization_on_random_block_matrices() {
        // xorshift64*: uniform in [0, 1).
        let mut s = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..300 {
            let active = 1 + (uniform() * 12.0) as usize;
            let tail = (uniform() * 4.0) as usize;
            let n = active + tail;
            let nlabels = 1 + (uniform() * 4.0) as usize;
            let labels: Vec<usize> = (0..active)
                .map(|_| 10 * (uniform() * nlabels as f64) as usize)
                .collect();
            // G Gᵀ + I restricted to the blocks is SPD (a principal-block-diagonal part of
            // an SPD matrix, up to a permutation); the tail is the identity.
            let g = DMatrix::from_fn(n, n, |_, _| 2.0 * uniform() - 1.0);
            let full = &g * g.transpose() + DMatrix::identity(n, n) * 0.1;
            let a = DMatrix::from_fn(n, n, |i, j| {
                if i < active && j < active {
                    if labels[i] == labels[j] {
                        full[(i, j)]
                    } else {
                        0.0
                    }
                } else if i == j {
                    1.0
                } else {
                    0.0
                }
            });
            let b: Vec<f64> = (0..n).map(|_| 2.0 * uniform() - 1.0).collect();
            let x = factor_and_solve(&mut Cholesky::with_unit_tail(n, tail), &a, &b);
            let y = factor_and_solve(&mut Cholesky::with_blocks(n, tail, &labels), &a, &b);
            assert_eq!(x, y, "case {case}: labels {labels:?}, tail {tail}");
            // The active block row-major in a larger matrix, at a random increasing map.
            let stride = active + 3;
            let mut map: Vec<usize> = (0..stride).collect();
            while map.len() > active {
                let k = (uniform() * map.len() as f64) as usize;
                map.remove(k.min(map.len() - 1));
            }
            let data = row_major_at(&a, &map, stride);
            let view = MassView {
                data: &data,
                stride,
                map: &map,
            };
            for mut viewed in [
                Cholesky::with_blocks(n, tail, &labels),
                Cholesky::with_unit_tail(n, tail),
            ] {
                viewed.factor_view(&view).unwrap();
                let mut z = b.clone();
                viewed.solve(&mut z);
                assert_eq!(x, z, "case {case}: from the view");
            }
            // Independent truth: nalgebra's Cholesky of the whole matrix.
            let reference = a
                .clone()
                .cholesky()
                .unwrap()
                .solve(&nalgebra::DVector::from_vec(b.clone()));
            for i in 0..n {
                assert!(
                    (x[i] - reference[i]).abs() <= 1e-10 * (1.0 + reference[i].abs()),
                    "case {case}: x[{i}] = {} against {}",
                    x[i],
                    reference[i]
                );
            }
        }
    }
}
