/* State of the arm twin kept outside its FMI variables (what units/arm_fmu.py keeps in
 * attributes): part of ModelValues, so FMU state get/set/serialise copies it too. */
#ifndef ARM_STATE_H
#define ARM_STATE_H

typedef struct {
    double x[12];              /* theta1..d6 and their rates [rad, m, rad/s, m/s] */
    double wrist[3];           /* theta7..theta9 [rad] */
    double wrist_rate[3];      /* their rates (dynamic wrist) [rad/s] */
    double stiffness[3];       /* K7, K8, K9 in use [N m/rad] */
    double kp, kd;             /* computed-torque gains [1/s^2, 1/s] */
    /* per step size (prepared when h changes) */
    double h;                  /* step the matrices were made for [s]; 0: none */
    double phi[4];             /* error transition over h, row-major */
    double wrist_phi[3][4];    /* wrist transitions over h (dynamic wrist) */
    int n_sub;                 /* RK4 substeps */
    int dynamic_wrist;         /* wrist_inertia > 0 */
    int rk4_only;              /* integrator = "rk4" */
    /* previous command, for derivative_estimate */
    int has_last;
    double last_t;             /* [s] */
    double last_qdd[6];        /* [rad/s^2, m/s^2] */
    double last_rates[3];      /* wrist rates [rad/s] */
    /* saturation reporting */
    int was_saturated;         /* the last step's mask was not 0 */
    int saturation_onsets;     /* onsets (0 -> 1) so far, logged up to ARM_MAX_SATURATION_WARNINGS */
} TwinState;

#endif
