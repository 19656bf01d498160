# The plant's kernels (arm + environment at the hand, eqs. 2.1 and 3.1) as C functions, for the
# control loop: ``from motorlearn.simulation._plant cimport plant_step, hand_measurements``.
# par (10,) the arm's parameters (ARM_PARAM_LAYOUT); M, B, K (2, 2) row-major [kg, N·s/m, N/m]
# and rest (2,) [m] the environment; state (4,) [θ₁, θ₂, θ̇₁, θ̇₂]; out (8,) [p, v, a, F].

cdef void coupled_dynamics(const double *par, const double *M, const double *B,
                           const double *K, const double *rest, double tau0, double tau1,
                           double q1, double q2, double w1, double w2,
                           double *r) noexcept nogil
cdef void hand_measurements(const double *state, double tau0, double tau1, const double *par,
                            const double *M, const double *B, const double *K,
                            const double *rest, double *out) noexcept nogil
cdef void plant_step(double *state, const double *tau, double dt, const double *par,
                     const double *M, const double *B, const double *K, const double *rest,
                     long method_id, long substeps, double *out) noexcept nogil
cdef void inverse_dynamics(const double *par, const double *M, const double *B,
                           const double *K, const double *rest, double q1, double q2,
                           double w1, double w2, double a1, double a2,
                           double *out) noexcept nogil
