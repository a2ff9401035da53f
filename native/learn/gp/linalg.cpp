// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/linalg.h"

#include <cmath>
#include <cstddef>
#include <stdexcept>

// OpenBLAS exports the Fortran LAPACK symbols and CBLAS. Declared here (gfortran ABI: hidden trailing
// string lengths) so the build does not depend on which cblas.h / lapacke.h variant is installed.
// COVERBAL_BLAS_PREFIX names a symbol prefix: PyPI's scipy-openblas32 (the OpenBLAS of the Windows and macOS
// builds, docs/platforms.md) exports every function as scipy_<name> so that it never clashes with another
// OpenBLAS loaded in the same process (Blender's own NumPy carries one).
#define COVERBAL_BLAS_CAT2(a, b) a##b
#define COVERBAL_BLAS_CAT(a, b) COVERBAL_BLAS_CAT2(a, b)
#ifdef COVERBAL_BLAS_PREFIX
#define COVERBAL_BLAS(name) COVERBAL_BLAS_CAT(COVERBAL_BLAS_PREFIX, name)
#else
#define COVERBAL_BLAS(name) name
#endif
#define dpotrf_ COVERBAL_BLAS(dpotrf_)
#define dpotri_ COVERBAL_BLAS(dpotri_)
#define dpotrs_ COVERBAL_BLAS(dpotrs_)
#define dsyrk_ COVERBAL_BLAS(dsyrk_)
#define dsymm_ COVERBAL_BLAS(dsymm_)
#define openblas_set_num_threads COVERBAL_BLAS(openblas_set_num_threads)
#define openblas_get_num_threads COVERBAL_BLAS(openblas_get_num_threads)
extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t uplo_len);
void dpotri_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t uplo_len);
void dpotrs_(const char* uplo, const int* n, const int* nrhs, const double* a, const int* lda, double* b,
             const int* ldb, int* info, std::size_t uplo_len);
void dsyrk_(const char* uplo, const char* trans, const int* n, const int* k, const double* alpha, const double* a,
            const int* lda, const double* beta, double* c, const int* ldc, std::size_t, std::size_t);
void dsymm_(const char* side, const char* uplo, const int* m, const int* n, const double* alpha, const double* a,
            const int* lda, const double* b, const int* ldb, const double* beta, double* c, const int* ldc,
            std::size_t, std::size_t);
void openblas_set_num_threads(int);
int openblas_get_num_threads(void);
}

namespace coverbal::gp {

namespace {
int as_int(Eigen::Index n) {
  if (n < 0 || n > 2000000000) throw std::invalid_argument("gp linalg: dimension out of range");
  return static_cast<int>(n);
}
void require_square(const Eigen::MatrixXd& A, const char* what) {
  if (A.rows() != A.cols()) throw std::invalid_argument(std::string("gp linalg: ") + what + " must be square");
}
}  // namespace

void set_blas_threads(int threads) {
  if (threads > 0) openblas_set_num_threads(threads);
}
int blas_threads() { return openblas_get_num_threads(); }

bool cholesky_lower(Eigen::MatrixXd& A) {
  require_square(A, "cholesky_lower: A");
  const int n = as_int(A.rows());
  if (n == 0) return true;
  int info = 0;
  dpotrf_("L", &n, A.data(), &n, &info, 1);
  return info == 0;
}

double log_det_from_cholesky(const Eigen::MatrixXd& L) {
  double s = 0;
  for (Eigen::Index i = 0; i < L.rows(); ++i) s += std::log(L(i, i));
  return 2 * s;
}

void cholesky_solve(const Eigen::MatrixXd& L, Eigen::MatrixXd& B) {
  require_square(L, "cholesky_solve: L");
  if (B.rows() != L.rows()) throw std::invalid_argument("gp linalg: cholesky_solve: B has the wrong row count");
  const int n = as_int(L.rows()), k = as_int(B.cols());
  if (n == 0 || k == 0) return;
  int info = 0;
  dpotrs_("L", &n, &k, L.data(), &n, B.data(), &n, &info, 1);
  if (info != 0) throw std::invalid_argument("gp linalg: dpotrs failed");
}

bool inverse_from_cholesky(Eigen::MatrixXd& A) {
  require_square(A, "inverse_from_cholesky: A");
  const int n = as_int(A.rows());
  if (n == 0) return true;
  int info = 0;
  dpotri_("L", &n, A.data(), &n, &info, 1);
  return info == 0;
}

void syrk_lower(double alpha, const Eigen::MatrixXd& A, double beta, Eigen::MatrixXd& C) {
  require_square(C, "syrk_lower: C");
  if (A.rows() != C.rows()) throw std::invalid_argument("gp linalg: syrk_lower: shape mismatch");
  const int n = as_int(C.rows()), k = as_int(A.cols());
  if (n == 0) return;
  const int lda = std::max(1, n);
  dsyrk_("L", "N", &n, &k, &alpha, A.data(), &lda, &beta, C.data(), &n, 1, 1);
}

void symm_lower(double alpha, const Eigen::MatrixXd& S, const Eigen::MatrixXd& B, double beta, Eigen::MatrixXd& C) {
  require_square(S, "symm_lower: S");
  if (B.rows() != S.rows() || C.rows() != S.rows() || C.cols() != B.cols())
    throw std::invalid_argument("gp linalg: symm_lower: shape mismatch");
  const int m = as_int(S.rows()), n = as_int(B.cols());
  if (m == 0 || n == 0) return;
  dsymm_("L", "L", &m, &n, &alpha, S.data(), &m, B.data(), &m, &beta, C.data(), &m, 1, 1);
}

void symmetrize_from_lower(Eigen::MatrixXd& A) {
  require_square(A, "symmetrize_from_lower: A");
  A.triangularView<Eigen::StrictlyUpper>() = A.transpose().triangularView<Eigen::StrictlyUpper>();
}

}  // namespace coverbal::gp
