//! Degree-2 (order-3) B-spline machinery: knot vectors, basis functions with first and
//! second derivatives, and the tensor-product surface the unit cell is made of — clamped
//! (open uniform knots) along u, periodic (uniform, wrapped) along v.
//!
//! No CAD kernel: the basis is the Cox–de Boor recurrence in the derivative form of Piegl &
//! Tiller (The NURBS Book, A2.3), specialised to degree 2. Parameters are in knot units:
//! u ∈ [0, rows − 2] with one span per unit, v ∈ [0, columns) with one span per column.

/// Degree of the surface in both directions (the paper's "3rd order").
pub const DEGREE: usize = 2;

/// Open uniform (clamped) knot vector for `n` control points of degree 2:
/// `[0, 0, 0, 1, 2, …, n − 2, n − 2, n − 2]` — `n + 3` knots, `n − 2` spans of unit length.
/// The curve interpolates its first and last control points and is tangent to the first
/// and last legs of the control polygon.
pub fn clamped_knots(n: usize) -> Vec<f64> {
    assert!(
        n >= 3,
        "a degree-2 clamped B-spline needs at least 3 control points"
    );
    let spans = n - 2;
    let mut k = vec![0.0; 3];
    for i in 1..spans {
        k.push(i as f64);
    }
    k.extend_from_slice(&[spans as f64; 3]);
    k
}

/// Basis values and derivatives on one span: `n[d][r]` is the d-th derivative of the r-th
/// nonzero basis function (control point `first + r`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpanBasis {
    pub first: usize,
    pub n: [[f64; 3]; 3],
}

/// Basis functions of degree 2 on the clamped knot vector of `npts` control points at
/// parameter `u` (clamped into range), with first and second derivatives. At an interior
/// knot the span to the right is used (the value is continuous; the second derivative jumps).
pub fn clamped_basis(npts: usize, u: f64) -> SpanBasis {
    let knots = clamped_knots(npts);
    let spans = npts - 2;
    let u = u.clamp(0.0, spans as f64);
    let span = (u.floor() as usize).min(spans - 1);
    basis_on_span(&knots, span + 2, u, span)
}

/// Piegl & Tiller A2.3 for p = 2, n = 2: `ks` is the knot index with
/// `knots[ks] <= u < knots[ks + 1]`; the nonzero functions are `ks − 2 ..= ks`.
fn basis_on_span(knots: &[f64], ks: usize, u: f64, first: usize) -> SpanBasis {
    const P: usize = DEGREE;
    let mut ndu = [[0.0f64; 3]; 3];
    let mut left = [0.0f64; 3];
    let mut right = [0.0f64; 3];
    ndu[0][0] = 1.0;
    for j in 1..=P {
        left[j] = u - knots[ks + 1 - j];
        right[j] = knots[ks + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    let mut ders = [[0.0f64; 3]; 3];
    for j in 0..=P {
        ders[0][j] = ndu[j][P];
    }
    for r in 0..=P {
        let (mut s1, mut s2) = (0usize, 1usize);
        let mut a = [[0.0f64; 3]; 2];
        a[0][0] = 1.0;
        for k in 1..=P {
            let mut d = 0.0;
            let rk = r as isize - k as isize;
            let pk = P - k;
            if r >= k {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                d = a[s2][0] * ndu[rk as usize][pk];
            }
            let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
            let j2 = if (r as isize - 1) <= pk as isize {
                k - 1
            } else {
                P - r
            };
            for j in j1..=j2 {
                let idx = (rk + j as isize) as usize;
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                d += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k][r] = d;
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    // Multiply by the correct factors p!/(p-k)!.
    let mut f = P as f64;
    for k in 1..=P {
        for j in 0..=P {
            ders[k][j] *= f;
        }
        f *= (P - k) as f64;
    }
    SpanBasis { first, n: ders }
}

/// Uniform periodic degree-2 basis on the span that starts at control point `k`, local
/// parameter `t ∈ [0, 1]`: the closed form (value, first, second derivative) for control
/// points `k, k+1, k+2` (indices taken modulo the column count by the caller).
pub fn periodic_basis(t: f64) -> [[f64; 3]; 3] {
    let s = 1.0 - t;
    [
        [0.5 * s * s, 0.5 + t * s, 0.5 * t * t],
        [-s, 1.0 - 2.0 * t, t],
        [1.0, -2.0, 1.0],
    ]
}

/// A degree-2 tensor-product B-spline surface: `rows × cols` control points, clamped in u
/// (rows), periodic in v (columns).
#[derive(Clone, Debug)]
pub struct Surface {
    pub rows: usize,
    pub cols: usize,
    /// Row-major control points, `rows * cols`.
    pub ctrl: Vec<[f64; 3]>,
}

/// Point and first partial derivatives of the surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub p: [f64; 3],
    pub su: [f64; 3],
    pub sv: [f64; 3],
}

impl Surface {
    pub fn at(&self, r: usize, c: usize) -> [f64; 3] {
        self.ctrl[r * self.cols + c % self.cols]
    }
    /// Number of u-spans (`rows − 2`); u ∈ [0, u_spans].
    pub fn u_spans(&self) -> usize {
        self.rows - 2
    }
    /// Evaluate at (u, v) with v in knot units (any real; wrapped).
    pub fn eval(&self, u: f64, v: f64) -> SurfacePoint {
        let bu = clamped_basis(self.rows, u);
        self.eval_with(&bu, v)
    }

    /// Evaluate with a precomputed u-basis (rings share it).
    pub fn eval_with(&self, bu: &SpanBasis, v: f64) -> SurfacePoint {
        let n = self.cols as f64;
        let vw = v.rem_euclid(n);
        let mut k = vw.floor() as usize;
        let mut t = vw - k as f64;
        if k >= self.cols {
            k = self.cols - 1;
            t = 1.0;
        }
        let bv = periodic_basis(t);
        let mut p = [0.0; 3];
        let mut su = [0.0; 3];
        let mut sv = [0.0; 3];
        for r in 0..3 {
            for c in 0..3 {
                let q = self.at(bu.first + r, k + c);
                let w0 = bu.n[0][r] * bv[0][c];
                let wu = bu.n[1][r] * bv[0][c];
                let wv = bu.n[0][r] * bv[1][c];
                for d in 0..3 {
                    p[d] += w0 * q[d];
                    su[d] += wu * q[d];
                    sv[d] += wv * q[d];
                }
            }
        }
        SurfacePoint { p, su, sv }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knots_are_clamped() {
        assert_eq!(clamped_knots(3), vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        assert_eq!(
            clamped_knots(5),
            vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 3.0, 3.0]
        );
    }

    #[test]
    fn clamped_basis_hand_values() {
        // 4 points, knots [0,0,0,1,2,2,2]. At u = 0.5 (span 0): N0 = (1-u)^2 = 0.25,
        // N1 = u(1-u) + u(2-u)/2 ... computed by hand: N1 = 0.5*0.5 + 0.5*1.5/2 = 0.625,
        // N2 = u^2/2 = 0.125.
        let b = clamped_basis(4, 0.5);
        assert_eq!(b.first, 0);
        let want = [0.25, 0.625, 0.125];
        for r in 0..3 {
            assert!((b.n[0][r] - want[r]).abs() < 1e-14, "{:?}", b.n);
        }
        // Derivatives: N0' = -2(1-u) = -1, N2' = u = 0.5, N1' = 0.5 (sum zero).
        let wantd = [-1.0, 0.5, 0.5];
        for r in 0..3 {
            assert!((b.n[1][r] - wantd[r]).abs() < 1e-14, "{:?}", b.n);
        }
        // Second derivatives: N0'' = 2, N1'' = -3, N2'' = 1.
        let want2 = [2.0, -3.0, 1.0];
        for r in 0..3 {
            assert!((b.n[2][r] - want2[r]).abs() < 1e-13, "{:?}", b.n);
        }
    }

    #[test]
    fn partition_of_unity_and_end_interpolation() {
        for npts in 3..9 {
            let spans = (npts - 2) as f64;
            for i in 0..=100 {
                let u = spans * i as f64 / 100.0;
                let b = clamped_basis(npts, u);
                let s: f64 = b.n[0].iter().sum();
                let d: f64 = b.n[1].iter().sum();
                assert!((s - 1.0).abs() < 1e-14 && d.abs() < 1e-12);
                assert!(b.n[0].iter().all(|&x| x >= -1e-15));
            }
            let b0 = clamped_basis(npts, 0.0);
            assert_eq!((b0.first, b0.n[0][0]), (0, 1.0));
            let b1 = clamped_basis(npts, spans);
            assert_eq!(b1.first, npts - 3);
            assert!((b1.n[0][2] - 1.0).abs() < 1e-15);
        }
        let t = periodic_basis(0.3);
        assert!((t[0].iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(t[1].iter().sum::<f64>().abs() < 1e-15);
    }

    #[test]
    fn c1_across_interior_knots() {
        // Value and first derivative agree from both sides of every interior knot.
        let pts = [0.0, 1.0, 3.0, -2.0, 5.0, 4.0];
        let f = |u: f64| {
            let b = clamped_basis(pts.len(), u);
            let v: f64 = (0..3).map(|r| b.n[0][r] * pts[b.first + r]).sum();
            let d: f64 = (0..3).map(|r| b.n[1][r] * pts[b.first + r]).sum();
            (v, d)
        };
        for k in 1..4 {
            let (a, da) = f(k as f64 - 1e-9);
            let (b, db) = f(k as f64);
            assert!((a - b).abs() < 1e-7 && (da - db).abs() < 1e-7, "knot {k}");
        }
    }

    #[test]
    fn periodic_surface_is_closed_and_c1_in_v() {
        // A 3 x 5 net: the v-direction wraps.
        let mut ctrl = Vec::new();
        for r in 0..3 {
            for c in 0..5 {
                let a = c as f64 * std::f64::consts::TAU / 5.0;
                ctrl.push([a.cos(), a.sin(), r as f64]);
            }
        }
        let s = Surface {
            rows: 3,
            cols: 5,
            ctrl,
        };
        let a = s.eval(0.4, 0.0);
        let b = s.eval(0.4, 5.0 - 1e-12);
        for d in 0..3 {
            assert!((a.p[d] - b.p[d]).abs() < 1e-9);
            assert!((a.sv[d] - b.sv[d]).abs() < 1e-9);
        }
        // The clamped end interpolates the last row; along v the knot points are midpoints of
        // control-point pairs (the uniform periodic rule).
        let m = s.eval(1.0, 2.0).p;
        let q = [s.at(2, 2), s.at(2, 3)];
        for d in 0..3 {
            assert!((m[d] - 0.5 * (q[0][d] + q[1][d])).abs() < 1e-14);
        }
    }
}
