//! Eigenvalues and eigenvectors of a small real nonsymmetric matrix.
//!
//! nalgebra's real Schur decomposition gives the eigenvalues (its
//! `complex_eigenvalues` can return NaN for an undecoupled 2×2 block with
//! real roots and loops without an iteration cap, so the Schur form is
//! computed here with [`nalgebra::linalg::Schur::try_new`] under a cap and
//! the 1×1/2×2 diagonal blocks are solved locally). Eigenvectors come from
//! inverse iteration on `(A − λI)` in complex arithmetic with a small
//! partial-pivoting LU: the shift is the Schur eigenvalue itself, whose
//! rounding error keeps the factorisation just non-singular (an exactly
//! zero pivot is replaced by `ε‖A‖`), so two or three solves from a fixed
//! start vector converge to the eigenvector. Both steps run on the
//! diagonally *balanced* matrix `D⁻¹AD` (Parlett–Reinsch, powers of two, so
//! exact), which matters here because the flight-dynamics states mix m/s and
//! rad; the vectors are mapped back with `D`.
//!
//! Vectors are normalised to unit 2-norm with their largest component real
//! and positive. For a defective eigenvalue (e.g. the repeated zeros of the
//! position states) inverse iteration returns one vector of the eigenspace;
//! the residual `‖Av − λv‖` is reported for every pair so callers can judge.

use nalgebra::linalg::Schur;
use nalgebra::{Complex, DMatrix, DVector};

/// Complex double.
pub type C64 = Complex<f64>;

/// Why an eigen-decomposition failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EigenError {
    /// The matrix is not square.
    #[error("matrix is not square")]
    NotSquare,
    /// The matrix has NaN or infinite entries.
    #[error("matrix has non-finite entries")]
    NonFinite,
    /// The Schur (implicit double-shift QR) iteration hit its cap.
    #[error("the Schur iteration did not converge")]
    NoConvergence,
}

/// One eigenvalue with its (right) eigenvector.
#[derive(Debug, Clone, PartialEq)]
pub struct EigenPair {
    /// Eigenvalue λ.
    pub value: C64,
    /// Eigenvector v, `‖v‖₂ = 1`, largest component real positive.
    pub vector: DVector<C64>,
    /// `‖Av − λv‖₂` (absolute; compare with `‖A‖`).
    pub residual: f64,
}

/// Diagonal balancing `B = D⁻¹ A D` (radix 2, no permutations); returns `B`
/// and the diagonal of `D`.
pub fn balance(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0; n];
    const RADIX: f64 = 2.0;
    for _sweep in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += b[(j, i)].abs();
                    r += b[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g && f < 1e150 {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g && f > 1e-150 {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                d[i] *= f;
                for j in 0..n {
                    b[(i, j)] /= f;
                    b[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    (b, d)
}

/// Eigenvalues of the 1×1 and 2×2 diagonal blocks of a real quasi-triangular
/// Schur form.
fn schur_eigenvalues(t: &DMatrix<f64>) -> Vec<C64> {
    let n = t.nrows();
    let mut out = Vec::with_capacity(n);
    let mut k = 0;
    while k < n {
        if k + 1 < n && t[(k + 1, k)] != 0.0 {
            let (a, b, c, d) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k)], t[(k + 1, k + 1)]);
            let half_tr = 0.5 * (a + d);
            let val = 0.5 * (a - d);
            let disc = b * c + val * val;
            if disc >= 0.0 {
                let s = disc.sqrt();
                out.push(C64::new(half_tr + s, 0.0));
                out.push(C64::new(half_tr - s, 0.0));
            } else {
                let s = (-disc).sqrt();
                out.push(C64::new(half_tr, s));
                out.push(C64::new(half_tr, -s));
            }
            k += 2;
        } else {
            out.push(C64::new(t[(k, k)], 0.0));
            k += 1;
        }
    }
    out
}

fn check(a: &DMatrix<f64>) -> Result<(), EigenError> {
    if a.nrows() != a.ncols() {
        return Err(EigenError::NotSquare);
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(EigenError::NonFinite);
    }
    Ok(())
}

fn eigenvalues_balanced(b: &DMatrix<f64>) -> Result<Vec<C64>, EigenError> {
    let n = b.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    if b.iter().all(|v| *v == 0.0) {
        return Ok(vec![C64::new(0.0, 0.0); n]);
    }
    let schur = Schur::try_new(b.clone(), f64::EPSILON, 200 * n.max(10))
        .ok_or(EigenError::NoConvergence)?;
    let (_, t) = schur.unpack();
    let ev = schur_eigenvalues(&t);
    if ev.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
        return Err(EigenError::NoConvergence);
    }
    Ok(ev)
}

/// Eigenvalues of a real square matrix (conjugate pairs adjacent, the one
/// with positive imaginary part first).
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<C64>, EigenError> {
    check(a)?;
    let (b, _) = balance(a);
    eigenvalues_balanced(&b)
}

/// LU factorisation with partial pivoting of a complex square matrix,
/// stored row-major in place; tiny pivots are lifted to `floor`.
struct ComplexLu {
    n: usize,
    lu: Vec<C64>,
    perm: Vec<usize>,
}

impl ComplexLu {
    fn new(mut m: Vec<C64>, n: usize, floor: f64) -> Self {
        let mut perm: Vec<usize> = (0..n).collect();
        for k in 0..n {
            // Pivot search.
            let mut p = k;
            let mut best = m[k * n + k].norm();
            for i in k + 1..n {
                let v = m[i * n + k].norm();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if p != k {
                for j in 0..n {
                    m.swap(k * n + j, p * n + j);
                }
                perm.swap(k, p);
            }
            if m[k * n + k].norm() < floor || !m[k * n + k].norm().is_finite() {
                m[k * n + k] = C64::new(floor, 0.0);
            }
            let piv = m[k * n + k];
            for i in k + 1..n {
                let l = m[i * n + k] / piv;
                m[i * n + k] = l;
                if l != C64::new(0.0, 0.0) {
                    for j in k + 1..n {
                        let u = m[k * n + j];
                        m[i * n + j] -= l * u;
                    }
                }
            }
        }
        Self { n, lu: m, perm }
    }

    fn solve(&self, b: &[C64]) -> Vec<C64> {
        let n = self.n;
        let mut x: Vec<C64> = self.perm.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            let row = &self.lu[i * n..i * n + i];
            let s: C64 = row.iter().zip(&x[..i]).map(|(l, v)| l * v).sum();
            x[i] -= s;
        }
        for i in (0..n).rev() {
            let row = &self.lu[i * n + i + 1..(i + 1) * n];
            let s: C64 = row.iter().zip(&x[i + 1..]).map(|(u, v)| u * v).sum();
            x[i] = (x[i] - s) / self.lu[i * n + i];
        }
        x
    }
}

fn norm2(v: &[C64]) -> f64 {
    v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}

/// Scale to unit 2-norm with the largest component real and positive.
fn normalise(v: &mut [C64]) {
    let n = norm2(v);
    if !(n > 0.0 && n.is_finite()) {
        return;
    }
    let mut big = C64::new(1.0, 0.0);
    let mut best = -1.0;
    for z in v.iter() {
        if z.norm() > best * (1.0 + 1e-9) {
            best = z.norm();
            big = *z;
        }
    }
    let phase = big.conj() / big.norm();
    for z in v.iter_mut() {
        *z = *z * phase / n;
    }
}

fn residual(a: &DMatrix<f64>, lambda: C64, v: &[C64]) -> f64 {
    let n = a.nrows();
    let mut r2 = 0.0;
    for i in 0..n {
        let mut s = -lambda * v[i];
        for j in 0..n {
            s += v[j] * a[(i, j)];
        }
        r2 += s.norm_sqr();
    }
    r2.sqrt()
}

fn inverse_iteration(b: &DMatrix<f64>, lambda: C64) -> Vec<C64> {
    let n = b.nrows();
    let scale = b
        .iter()
        .map(|v| v.abs())
        .fold(0.0, f64::max)
        .max(lambda.norm());
    let floor = f64::EPSILON * scale.max(f64::MIN_POSITIVE);
    let mut m = vec![C64::new(0.0, 0.0); n * n];
    for i in 0..n {
        for j in 0..n {
            m[i * n + j] = C64::new(b[(i, j)], 0.0);
        }
        m[i * n + i] -= lambda;
    }
    let lu = ComplexLu::new(m, n, floor);
    // A start vector with no special structure (not orthogonal to any
    // eigenvector in practice).
    let mut x: Vec<C64> = (0..n)
        .map(|k| C64::new(1.0 + 0.37 * k as f64, 0.11 * (k as f64 + 1.0).sqrt()))
        .collect();
    normalise(&mut x);
    for _ in 0..4 {
        let mut y = lu.solve(&x);
        if y.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            break;
        }
        normalise(&mut y);
        x = y;
    }
    x
}

/// Eigenvector of `a` for the (approximate) eigenvalue `lambda` by inverse
/// iteration; returns the vector (unit norm, largest component real
/// positive) and the residual `‖Av − λv‖₂`.
pub fn eigenvector(a: &DMatrix<f64>, lambda: C64) -> (DVector<C64>, f64) {
    let (b, d) = balance(a);
    let v = eigenvector_balanced(&b, &d, lambda);
    let r = residual(a, lambda, v.as_slice());
    (v, r)
}

fn eigenvector_balanced(b: &DMatrix<f64>, d: &[f64], lambda: C64) -> DVector<C64> {
    let xb = inverse_iteration(b, lambda);
    let mut v: Vec<C64> = xb.iter().zip(d).map(|(z, s)| z * *s).collect();
    normalise(&mut v);
    DVector::from_vec(v)
}

/// All eigenvalues with eigenvectors. Conjugate pairs come adjacent (positive
/// imaginary part first) and their vectors are exact conjugates.
pub fn eigen(a: &DMatrix<f64>) -> Result<Vec<EigenPair>, EigenError> {
    check(a)?;
    let (b, d) = balance(a);
    let values = eigenvalues_balanced(&b)?;
    let mut out: Vec<EigenPair> = Vec::with_capacity(values.len());
    let mut k = 0;
    while k < values.len() {
        let lam = values[k];
        let v = eigenvector_balanced(&b, &d, lam);
        let r = residual(a, lam, v.as_slice());
        let pair_next = lam.im != 0.0 && k + 1 < values.len() && values[k + 1] == lam.conj();
        out.push(EigenPair {
            value: lam,
            vector: v.clone(),
            residual: r,
        });
        if pair_next {
            out.push(EigenPair {
                value: lam.conj(),
                vector: v.map(|z| z.conj()),
                residual: r,
            });
            k += 2;
        } else {
            k += 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Block diagonal of 2×2 "rotation-damping" blocks [σ ω; −ω σ] and some
    /// real entries, hidden by a similarity transform.
    fn test_matrix() -> (DMatrix<f64>, Vec<C64>) {
        let blocks = [(-0.5, 3.0), (0.02, 0.4), (-4.0, 12.0)];
        let reals = [-20.0, 0.05, 0.0];
        let n = 2 * blocks.len() + reals.len();
        let mut d = DMatrix::<f64>::zeros(n, n);
        let mut expect = Vec::new();
        for (i, &(s, w)) in blocks.iter().enumerate() {
            let k = 2 * i;
            d[(k, k)] = s;
            d[(k + 1, k + 1)] = s;
            d[(k, k + 1)] = w;
            d[(k + 1, k)] = -w;
            expect.push(C64::new(s, w));
            expect.push(C64::new(s, -w));
        }
        for (i, &r) in reals.iter().enumerate() {
            let k = 2 * blocks.len() + i;
            d[(k, k)] = r;
            expect.push(C64::new(r, 0.0));
        }
        // A badly scaled, well-conditioned similarity.
        let mut p = DMatrix::<f64>::identity(n, n);
        for i in 0..n {
            for j in 0..n {
                p[(i, j)] += 0.3 * ((i * 7 + j * 3) % 5) as f64 / 5.0 - 0.1;
            }
            p[(i, i)] *= [1.0, 100.0, 0.01][i % 3];
        }
        let pinv = p.clone().try_inverse().unwrap();
        (&p * d * pinv, expect)
    }

    #[test]
    fn recovers_block_diagonal_spectrum_and_vectors() {
        let (a, expect) = test_matrix();
        let pairs = eigen(&a).unwrap();
        assert_eq!(pairs.len(), expect.len());
        let an = a.norm();
        for e in &expect {
            let best = pairs
                .iter()
                .map(|p| (p.value - e).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(best < 1e-9 * (1.0 + e.norm()), "missing {e}: {best}");
        }
        for p in &pairs {
            assert!((p.vector.norm() - 1.0).abs() < 1e-12);
            assert!(
                p.residual < 1e-10 * an,
                "{} residual {}",
                p.value,
                p.residual
            );
            // Independent check of the residual.
            let ac = a.map(|v| C64::new(v, 0.0));
            let r = (&ac * &p.vector - p.vector.map(|z| z * p.value)).norm();
            assert!(r < 1e-10 * an);
        }
    }

    #[test]
    fn two_by_two_rotation_damping() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, -2.0, -1.0]);
        let p = eigen(&a).unwrap();
        assert!((p[0].value - C64::new(-1.0, 2.0)).norm() < 1e-14);
        assert!((p[1].value - C64::new(-1.0, -2.0)).norm() < 1e-14);
        // Eigenvector of [σ ω; −ω σ] for σ + iω is (1, i)/√2.
        let v = &p[0].vector;
        assert!((v[0] - C64::new(0.5f64.sqrt(), 0.0)).norm() < 1e-12);
        assert!((v[1] - C64::new(0.0, 0.5f64.sqrt())).norm() < 1e-12);
    }

    #[test]
    fn real_roots_in_a_2x2_block_and_degenerate_inputs() {
        // Real distinct roots 3 and −2, no NaN.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 0.0]);
        let mut ev: Vec<f64> = eigenvalues(&a).unwrap().iter().map(|z| z.re).collect();
        ev.sort_by(f64::total_cmp);
        assert!((ev[0] + 2.0).abs() < 1e-12 && (ev[1] - 3.0).abs() < 1e-12);
        assert!(eigenvalues(&DMatrix::zeros(3, 3))
            .unwrap()
            .iter()
            .all(|z| z.norm() == 0.0));
        assert_eq!(
            eigenvalues(&DMatrix::from_element(2, 2, f64::NAN)),
            Err(EigenError::NonFinite)
        );
        assert_eq!(
            eigenvalues(&DMatrix::zeros(2, 3)),
            Err(EigenError::NotSquare)
        );
        // A Jordan block: defective, one eigenvector.
        let j = DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 2.0]);
        let p = eigen(&j).unwrap();
        for e in &p {
            assert!((e.value.re - 2.0).abs() < 1e-4);
            assert!(e.vector[0].norm() > 0.999, "{:?}", e.vector);
        }
    }
}
