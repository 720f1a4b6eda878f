/* wb.h: a manipulator's controller (19) (Hwang 1985) as a C99 library: the interface. workbench's fixed
 * source (in workbench/export/c/manipulator/) written with the prefix "wb", here replaced; the design is in
 * wb_config.h (its period, sizes, torque limits' origin), wb_data.c (each scenario's parameters and the path's
 * reference table) and wb_law.c (the law, by casadi's code generation). Do not edit: re-export after a design change.
 * Call wb_step once per controller period T = WB_PERIOD s: it reads q, q-dot and writes the joint
 * torques. No malloc, no globals (the scenarios are const data): re-entrant. Units: SI (rad, rad/s, N m).
 * The joint angles are absolute (the law's kinematics need them): the path starts where the arm is at
 * the first step. Every input is checked every period (finite, |q| within q_range, |q-dot| within dq_max,
 * q within dq_max T of the last reading): a fault latches, the torques are 0 from that period on,
 * out.fault names it; wb_reset starts the path again from where the arm is. No NaN leaves step,
 * and every torque is within +-torque_limit (wb_config.h says where it comes from).
 */
#ifndef WB_H
#define WB_H

#include "wb_config.h"  /* wb_real, WB_PERIOD, WB_SZ_W, WB_SZ_IW, WB_NREF, WB_SCENARIOS */

typedef struct {
    long L;                      /* periods in the reference table; past its end the last row holds */
    wb_real par[6];        /* load at the hand (kg), length unit u (m), adapt (0/1), full law (0/1),
                                    load known to g(q) (0/1), load time (s): as the engine ran the scenario */
    const wb_real *ref;    /* L x WB_NREF row-major: t, r_d (3), r_d-dot (3), J_s (9), J_s-dot (9)
                                    of the path, A_p1 (9), A_p2 (9) of (17) */
    wb_real torque_limit[3];  /* N m per joint */
    wb_real q_range, dq_max;  /* |q_j| (rad), |q-dot_j| (rad/s) beyond these: a fault */
} wb_params;

enum { WB_OK = 0, WB_FAULT_NOT_FINITE = 1, WB_FAULT_RANGE = 2, WB_FAULT_JUMP = 3, WB_FAULT_NUMERIC = 4 };

typedef struct {
    wb_real q[3];          /* joint angles, rad */
    wb_real dq[3];         /* joint rates, rad/s */
} wb_inputs;

typedef struct {
    wb_real torque[3];     /* joint torques T of (11), N m (after the torque limit; 0 after a fault) */
    int fault;                   /* WB_OK, or why the controller stopped (latched until wb_reset) */
} wb_outputs;

typedef struct {
    const wb_params *p;
    long k;                      /* periods so far */
    wb_real a[21];         /* the integrals of (38)/(47): of v.dr_s', v.d(dr_s)', v */
    wb_real zm[6];         /* the reference model's state (40), in the controller's length unit */
    wb_real w[WB_SZ_W + 1];
    long long int iw[WB_SZ_IW + 1];
    wb_real q_prev[3];     /* the last reading (the jump check) */
    int fault;
} wb_state;

void wb_init(wb_state *s, const wb_params *p);
void wb_step(wb_state *s, const wb_inputs *in, wb_outputs *out);
/* clear a fault: the path starts again from where the arm is at the next step */
void wb_reset(wb_state *s);
/* each scenario's parameters, by name (the X-macro WB_SCENARIOS of wb_config.h; '-' written '_') */
#define WB_DECLARE_SCENARIO(cname, name) extern const wb_params wb_scenario_##cname;
WB_SCENARIOS(WB_DECLARE_SCENARIO)
#undef WB_DECLARE_SCENARIO
/* by the scenario's name; NULL if none */
const wb_params *wb_scenario(const char *name);

#endif
