// The pose of the models, rotation(quat(w, x, y, z)) of spec/language.md (normalised:
// s = 2 / (w^2 + x^2 + y^2 + z^2), R = I + s A), written by hand: the matrix for any
// scalar type (Ceres Jets), and for doubles its four derivatives dR/dq_k.
#ifndef DAG_BENCH_POSE_H_
#define DAG_BENCH_POSE_H_

namespace pose {

// A(q) with R = I + s A, row-major.
template <typename T>
void QuatA(const T& w, const T& x, const T& y, const T& z, T A[9]) {
  A[0] = -(y * y + z * z);
  A[1] = x * y - w * z;
  A[2] = x * z + w * y;
  A[3] = x * y + w * z;
  A[4] = -(x * x + z * z);
  A[5] = y * z - w * x;
  A[6] = x * z - w * y;
  A[7] = y * z + w * x;
  A[8] = -(x * x + y * y);
}

template <typename T>
void QuatRotation(const T* q, T R[9]) {
  const T s = T(2.0) / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  T A[9];
  QuatA(q[0], q[1], q[2], q[3], A);
  for (int i = 0; i < 9; ++i) R[i] = s * A[i];
  R[0] += T(1.0);
  R[4] += T(1.0);
  R[8] += T(1.0);
}

// R and dR/dq_k (k = 0..3: w x y z), each row-major.
inline void QuatRotationAndDerivatives(const double* q, double R[9], double dR[4][9]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double n = w * w + x * x + y * y + z * z;
  const double s = 2.0 / n;
  double A[9];
  QuatA(w, x, y, z, A);
  const double dA[4][9] = {
      {0, -z, y, z, 0, -x, -y, x, 0},
      {0, y, z, y, -2 * x, -w, z, w, -2 * x},
      {-2 * y, x, w, x, 0, z, -w, z, -2 * y},
      {-2 * z, -w, x, w, -2 * z, y, x, y, 0},
  };
  for (int i = 0; i < 9; ++i) R[i] = s * A[i];
  R[0] += 1.0;
  R[4] += 1.0;
  R[8] += 1.0;
  for (int k = 0; k < 4; ++k) {
    const double ds = -2.0 * s * q[k] / n;
    for (int i = 0; i < 9; ++i) dR[k][i] = ds * A[i] + s * dA[k][i];
  }
}

}  // namespace pose

#endif  // DAG_BENCH_POSE_H_
