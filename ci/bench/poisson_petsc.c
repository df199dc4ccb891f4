/* Reference for the Poisson benchmark: the same finite-volume matrix meniscus assembles
 * on the uniform N^3 hexahedral unit cube (7-point stencil, face coefficient k*h, Dirichlet
 * faces 2*k*h), the same right-hand side (f = 3 pi^2 sin(pi x) sin(pi y) sin(pi z) and
 * exact boundary values), solved by the same PETSc with the same options (prefix u_).
 * Prints the KSPSolve wall time (setup included) and the iteration count.
 *
 *   poisson_petsc -n 64 -u_ksp_type cg -u_pc_type hypre ... */
#include <petscksp.h>
#include <math.h>

static double exact(double x, double y, double z) {
  return sin(M_PI * x) * sin(M_PI * y) * sin(M_PI * z);
}

int main(int argc, char **argv) {
  PetscInt n = 32, its, lo, hi;
  Mat A;
  Vec b, u;
  KSP ksp;
  double t0, t1, h;
  PetscMPIInt rank;

  PetscCall(PetscInitialize(&argc, &argv, NULL, NULL));
  PetscCall(PetscOptionsGetInt(NULL, NULL, "-n", &n, NULL));
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  h = 1.0 / n;
  PetscInt N = n * n * n;
  PetscCall(MatCreateAIJ(PETSC_COMM_WORLD, PETSC_DECIDE, PETSC_DECIDE, N, N, 7, NULL, 6, NULL, &A));
  PetscCall(MatGetOwnershipRange(A, &lo, &hi));
  PetscCall(MatCreateVecs(A, &u, &b));
  for (PetscInt row = lo; row < hi; row++) {
    PetscInt i = row % n, j = (row / n) % n, k = row / (n * n);
    double x = (i + 0.5) * h, y = (j + 0.5) * h, z = (k + 0.5) * h;
    double diag = 0.0, rhs = 3.0 * M_PI * M_PI * exact(x, y, z) * h * h * h;
    PetscInt cols[7];
    double vals[7];
    int m = 1;
    int di[6] = {-1, 1, 0, 0, 0, 0}, dj[6] = {0, 0, -1, 1, 0, 0}, dk[6] = {0, 0, 0, 0, -1, 1};
    for (int f = 0; f < 6; f++) {
      PetscInt ii = i + di[f], jj = j + dj[f], kk = k + dk[f];
      if (ii < 0 || ii >= n || jj < 0 || jj >= n || kk < 0 || kk >= n) {
        double xf = x + 0.5 * h * di[f], yf = y + 0.5 * h * dj[f], zf = z + 0.5 * h * dk[f];
        diag += 2.0 * h;
        rhs += 2.0 * h * exact(xf, yf, zf);
      } else {
        diag += h;
        cols[m] = ii + n * (jj + n * kk);
        vals[m] = -h;
        m++;
      }
    }
    cols[0] = row;
    vals[0] = diag;
    PetscCall(MatSetValues(A, 1, &row, m, cols, vals, INSERT_VALUES));
    PetscCall(VecSetValue(b, row, rhs, INSERT_VALUES));
  }
  PetscCall(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
  PetscCall(VecAssemblyBegin(b));
  PetscCall(VecAssemblyEnd(b));
  PetscCall(VecSet(u, 0.0));

  PetscCall(KSPCreate(PETSC_COMM_WORLD, &ksp));
  PetscCall(KSPSetOptionsPrefix(ksp, "u_"));
  PetscCall(KSPSetOperators(ksp, A, A));
  PetscCall(KSPSetFromOptions(ksp));
  PetscCall(KSPSetInitialGuessNonzero(ksp, PETSC_TRUE));
  MPI_Barrier(PETSC_COMM_WORLD);
  t0 = MPI_Wtime();
  PetscCall(KSPSolve(ksp, b, u));
  t1 = MPI_Wtime();
  PetscCall(KSPGetIterationNumber(ksp, &its));

  /* L2 error against the exact solution at cell centres, as meniscus reports it. */
  const PetscScalar *ua;
  double err2 = 0.0, all;
  PetscCall(VecGetArrayRead(u, &ua));
  for (PetscInt row = lo; row < hi; row++) {
    PetscInt i = row % n, j = (row / n) % n, k = row / (n * n);
    double e = ua[row - lo] - exact((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h);
    err2 += e * e * h * h * h;
  }
  PetscCall(VecRestoreArrayRead(u, &ua));
  MPI_Allreduce(&err2, &all, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  if (rank == 0)
    printf("{\"unknowns\": %d, \"solve_s\": %.6f, \"iterations\": %d, \"l2_error\": %.6e}\n",
           (int)N, t1 - t0, (int)its, sqrt(all));
  PetscCall(KSPDestroy(&ksp));
  PetscCall(MatDestroy(&A));
  PetscCall(VecDestroy(&u));
  PetscCall(VecDestroy(&b));
  PetscCall(PetscFinalize());
  return 0;
}
