/* Van der Pol oscillator (FMI 2.0 model exchange), the model of the Reference FMU
 * VanDerPol: x0' = x1, x1' = mu (1 - x0^2) x1 - x0. */
#define NR 5
#define NX 2
#define NZ 0
#ifndef ME_SLAVE
#define ME_SLAVE "me2_slave.c"  /* or "me3_slave.c": the same model as FMI 3.0 */
#endif
#include ME_SLAVE
enum { X0, X1, DX0, DX1, MU };
static const double model_start[NR] = {2.0, 0.0, 0.0, 0.0, 1.0};

static void model_eval(Model *m) {
    R[DX0] = R[X1];
    R[DX1] = R[MU] * (1.0 - R[X0] * R[X0]) * R[X1] - R[X0];
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m) { (void)m; }
