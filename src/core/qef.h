/* Internal, below every module: the Dual Contouring quadratic error function, shared by
 * src/dual (the DC solve) and src/ndc (the ground-truth targets) (docs/dc.md "QEF solve").
 *
 * E(x) = sum_i (n_i . (x - p_i))^2 over a cell's Hermite samples (p_i, n_i), kept as additive
 * sufficient statistics, so samples can be added in any grouping:
 *   ata = sum n n^T (symmetric, stored xx xy xz yy yz zz), atb = sum n (n . p),
 *   psum = sum p (for the mass point), count. All in double. */
#ifndef SDC__QEF_H
#define SDC__QEF_H

typedef struct sdc__qef {
    double ata[6];
    double atb[3];
    double psum[3];
    int count;
} sdc__qef;

/* Adds the plane through p with normal n (n may be zero: then only the mass point changes). */
void sdc__qef_add(sdc__qef *q, const double p[3], const double n[3]);

/* Eigen decomposition of the symmetric 3x3 matrix a (xx xy xz yy yz zz) by cyclic Jacobi
 * rotations: a = V diag(w) V^T, eigenvector c in column c of vecs (vecs[r*3+c]). */
void sdc__sym3_eigen(const double a[6], double w[3], double vecs[9]);

/* Minimiser of E closest to the mass point m = psum/count:
 *   x = m + pinv(ata) (atb - ata m),
 * pinv dropping eigenvalues below cutoff * the largest. Returns 1 and x = m (the fallback)
 * when every eigenvalue is dropped or the result is not finite, else 0. Needs count > 0. */
int sdc__qef_solve(const sdc__qef *q, double cutoff, double x[3]);

#endif
