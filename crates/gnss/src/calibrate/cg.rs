//! A Jacobi-preconditioned conjugate-gradient solver for the map fit's sparse, symmetric
//! positive-definite normal equations (a 9-point stencil per grid node: a dense solver
//! would need the whole 8 000 × 8 000 matrix).

/// Solves `A x = rhs`, `A` given by `apply(x, y)` (y = A x) and its diagonal; stops at a
/// residual 1e-10 of `|rhs|` or after 5000 iterations.
pub(super) fn conjugate_gradients(
    apply: impl Fn(&[f64], &mut [f64]),
    diag: &[f64],
    rhs: &[f64],
) -> Vec<f64> {
    let nodes = rhs.len();
    let mut x = vec![0.0; nodes];
    let mut r = rhs.to_vec();
    let mut z: Vec<f64> = r.iter().zip(diag).map(|(r, d)| r / d).collect();
    let mut p = z.clone();
    let mut ap = vec![0.0; nodes];
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let norm0 = rhs.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-30);
    for _ in 0..5000 {
        apply(&p, &mut ap);
        let pap: f64 = p.iter().zip(&ap).map(|(a, b)| a * b).sum();
        if pap <= 0.0 {
            break;
        }
        let alpha = rz / pap;
        for k in 0..nodes {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        if r.iter().map(|v| v * v).sum::<f64>().sqrt() < 1e-10 * norm0 {
            break;
        }
        for k in 0..nodes {
            z[k] = r[k] / diag[k];
        }
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for k in 0..nodes {
            p[k] = z[k] + beta * p[k];
        }
    }
    x
}
