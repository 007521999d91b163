/* A stair (FMI 2.0 model exchange), the model of the Reference FMU Stair: a discrete
 * counter that starts at 1 and goes up by one at the time events t = 1, 2, 3 ... s;
 * x' = counter (its integral, so that the model has a state). */
#include <math.h>
#define NR 3
#define NX 1
#define NZ 0
#ifndef ME_SLAVE
#define ME_SLAVE "me2_slave.c"  /* or "me3_slave.c": the same model as FMI 3.0 */
#endif
#include ME_SLAVE
enum { X, DX, COUNTER };
static const double model_start[NR] = {0.0, 0.0, 1.0};

static void model_eval(Model *m) { R[DX] = R[COUNTER]; }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m) {
    double whole = floor(m->s.t + 1e-9);  /* the seconds begun, an event at a whole second included */
    R[COUNTER] = 1.0 + whole;
    m->s.has_next = 1;
    m->s.next_event = whole + 1.0;
}
