/* wb.h: a flexible arm's controllers (Feliu, Rattan & Brown 1989) as a C99 library: the interface.
 * workbench's fixed source (in workbench/export/c/arm/) written with the prefix "wb", here replaced: the design's numbers
 * are in wb_config.h (the sizes, the options compiled in, which design and when) and wb_data.c (each
 * scenario's parameters and reference tables). Do not edit: re-run `workbench export` after a design change.
 *
 * Call wb_init once with the sensors as they read at power-up (they are the origin: the arm
 * at rest there; NULL: the sensors' own zero), then wb_step every base period T_i (the inner loop's,
 * WB_TI s; the params' Ti): read the sensors, step, write out.current to the amplifier. The step runs
 * the outer loop every WB_KO ticks. No malloc, no globals: re-entrant.
 * Signs: positive current gives positive motor torque K*i and a positive theta_m; every angle is
 * measured from the hub's reference line, positive the same way (the design's model (1)-(3)).
 * Units: angles rad, current A, the payload estimate in the design file's mass unit; the strain gauge
 * (if the design measures it) in the design's torque unit, the accelerometer rad/s^2.
 * After a scenario's last tick the references hold their final values: the controller holds the
 * goal indefinitely. Every input is checked every tick (not finite, beyond its range, an encoder
 * jump faster than the motor can turn): a fault latches, out.current is 0 from that tick on and
 * out.fault names the cause; wb_reset starts again from the sensors as they read then.
 * No NaN leaves wb_step, and |out.current| <= the amplifier's limit always.
 */
#ifndef WB_H
#define WB_H

#include "wb_config.h"  /* wb_real, WB_N, WB_SENSORS, WB_QP_N, ...: the design's sizes and options */

#define WB_D (2 + 2 * WB_N)  /* the arm's state (theta_m, omega_m, Theta, Theta-dot) */
#define WB_GEN_F (2 + 2 * WB_N)  /* run-time moves: the generator's filters (21) theta'_mr, theta''_mr, Theta'_r, Theta''_r */
#define WB_GEN_R 4          /* the profile's highest order (quasi-parabolic) */
#define WB_GEN_PIECES 10    /* a move's profile pieces, at most (Fig. 6) */
#define WB_REF_W (4 + 2 * WB_N)  /* the references of one tick: theta'_mr, theta''_mr, Theta'_r, Theta''_r, P_p, P_p'' */
#define WB_RING (WB_OUTER_DELAY * WB_KO + WB_KO + 1)  /* the references kept: the outer sample's, and its delay's */
#define WB_MOVE_TIME_MAX 3600.0  /* s: the longest move wb_move takes */

/* why a fault latched (out.fault; 0: none) */
enum { WB_OK = 0, WB_FAULT_NOT_FINITE = 1, WB_FAULT_RANGE = 2, WB_FAULT_JUMP = 3, WB_FAULT_NUMERIC = 4 };
/* what wb_move returns (0: the move started) */
enum { WB_MOVE_STARTED = 0, WB_MOVE_BUSY = 1, WB_MOVE_BAD = 2, WB_MOVE_FAULTED = 3, WB_MOVE_TABLES = 4 };
#if WB_QP_N > 0
/* The QP feedforward's workspace (see wb.c, "The QP feedforward"): in double whatever the
   library's precision. */
#define WB_QP_M (2 * WB_N + 1)   /* equality rows: x_N = (D 1, 0) and u_(N-1) = D */
#define WB_QP_K (WB_QP_N + WB_QP_M)  /* working rows at most */
typedef struct {
    double P[WB_QP_N * WB_QP_N], L[WB_QP_N * WB_QP_N];  /* Hessian, its Cholesky factor */
    double E[WB_QP_M * WB_QP_N], e[WB_QP_M], q[WB_QP_N];
    double x0[WB_QP_N], x[WB_QP_N], y[WB_QP_N], z[WB_QP_N], h[4 * WB_QP_N];
    double Y[WB_QP_K * WB_QP_N];   /* P^-1 n_a for each working row a */
    double S[WB_QP_K * WB_QP_K];   /* the Schur complement N_W P^-1 N_W', factored */
    double lam[WB_QP_K], r[WB_QP_K];
    int W[WB_QP_K], nW, n;               /* the working inequalities; the horizon */
} wb_qp_work;
#endif
typedef struct {
    int ko;              /* outer period in base ticks */
    int lead;            /* the outer delay in base ticks: references run ahead by it */
    long k_est;          /* the tick whose estimate tunes the controller (Sec. 5.2) */
    long k2, k3;         /* four-phase: starts of phases 3 and 4 (-1 for a move) */
    int four_phase;      /* 1: the four-phase experiment (Sec. 6.2.3), 0: a move */
    int minphase;        /* 1: the minimum-phase loop (7)/(27), 0: the general scheme */
    int adaptive;        /* 1: the estimate tunes the controller at k_est */
    int retune;          /* 0: keep Lambda, 1: (35)/(36), 2: (35)/(36) on the tip's gains, 3: re-place the poles */
    int est_kind;        /* 0: acceleration (18), 1: velocity, 2: double integral (19) */
    int fit;             /* parabola points of the estimator */
    long L;              /* length of the reference tables (base ticks) */
    wb_real D;          /* the move's distance, rad */
    wb_real Ti, To;     /* base and outer periods, s */
    wb_real pd[4];      /* minimum phase: K, z0, zp of G_c(z) (27), eta gain */
    wb_real theta_gains[WB_N];   /* the linearising loop (7) */
    wb_real w2[WB_FIT_MAX], w1[WB_FIT_MAX];  /* parabola weights: 2nd, 1st derivative */
    wb_real a_lp;       /* the estimator's low-pass pole exp(-a T_i) (0: none) */
    wb_real f_row[WB_N + 1];     /* f = f_row[:n].Theta + f_row[n].theta_m (tip row of (1)) */
    wb_real A[2], B[2]; /* A(z), B(z) of Fig. 3 (A/rad) */
    wb_real comp[WB_N + 6];      /* (4): H (n), h_{n+1}, CF, K, the friction law (0 sign, 1 deadband, 2 smooth, 3 error), its width (rad/s), its error width (rad) */
    wb_real current_limit;             /* A */
    wb_real m_nom;      /* the nominal tip mass */
    wb_real gain[2 * WB_N];      /* Lambda (13): Theta gains, then Theta-dot gains */
    wb_real stiffness[WB_N * WB_N], input[WB_N], masses[WB_N];  /* EI.A, EI.B, m of (1), for retune 3 */
    wb_real charpoly[2 * WB_N + 1];  /* retune 3: the nominal closed-loop poles' characteristic polynomial, monic */
    const wb_real *ref_p, *ref_s;      /* (21): theta'_mr, theta''_mr per base tick, length L */
    const wb_real *Th_p, *Th_s;        /* Theta'_r, Theta''_r per base tick, L x N row-major */
    const wb_real *cmd1;               /* phase 1: the nominal feedforward command, length L */
    const wb_real *p0, *p2;            /* minimum phase: P_p and its 2nd derivative, length L */
    int qp;                  /* 1: phases 1 and 3 by the QP feedforward, phase 3's re-solved at the estimate */
    int qp_n, qp_n_active;   /* its horizon (outer periods); the nominal optimum's active inequalities */
    const int *qp_active;    /* their ids: one side of a row of [I; Delta] (qp_solver's module doc) */
    double qp_w, qp_motor_max, qp_rate;  /* effort weight; |theta_m| bound, rad; rate bound x To, rad */
    const double *qp_r;      /* P_p at (k + f) To, f = 1/4, 1/2, 3/4, 1, k < qp_n: 4 qp_n */
    const double *qp_u_nom;  /* the nominal optimum, qp_n: phase 3's command when the re-solve fails */
    wb_real angle_range;   /* |theta_m|, |Theta_j| from the origin beyond this: a fault (rad) */
    wb_real jump_max;      /* |theta_m(k) - theta_m(k-1)| beyond this: a fault (rad; the motor's top speed K i_max / V over T_i, and 2 counts) */
    wb_real sensor_range[2];  /* |root strain| (torque unit), |tip acceleration| (rad/s^2) beyond these: a fault */
    int obs_code[WB_SENSORS > 0 ? WB_SENSORS : 1];  /* each filter row's sensor: 0 theta_m, 2 root strain, 3 tip acceleration */
    wb_real obs_A[WB_D * WB_D], obs_b[WB_D];  /* the nominal arm at T_i, row-major */
    wb_real obs_C[(WB_SENSORS > 0 ? WB_SENSORS : 1) * WB_D], obs_Dc[WB_SENSORS > 0 ? WB_SENSORS : 1];
    wb_real obs_L[WB_D * (WB_SENSORS > 0 ? WB_SENSORS : 1)];  /* the filter's gain, D x SENSORS row-major */
    /* run-time moves (online 1: no tables; wb_move drives the generator of workbench.control.moves) */
    int online;
    int profile;             /* the moves' profile: 2 parabolic, 4 quasi-parabolic (Fig. 6): its order r */
    wb_real transition;     /* quasi-parabolic: each ramp's share of the half-move */
    int gen_off[WB_GEN_F + 1];      /* filter f's states: gen_off[f] .. gen_off[f+1]-1 */
    int gen_phi_off[WB_GEN_F + 1];  /* its transition block in gen_Phi, row-major */
    wb_real gen_Phi[WB_GEN_PHI], gen_gam[WB_GEN_M], gen_C[WB_GEN_M];  /* each filter's rest H */
    wb_real gen_d[WB_GEN_F], gen_g[WB_GEN_F * WB_GEN_R];  /* H's direct term; G's Taylor weights of P_p .. P_p^(r-1) */
    wb_real taylor[WB_GEN_R * WB_GEN_R], taylor_u[WB_GEN_R];  /* the profile over one tick, exact */
    int n_moves;             /* the scenario's moves (wb_play_scenario: the replay harness, the tests) */
    const long *move_tick;   /* each move's command tick */
    const wb_real *move_goal, *move_time;  /* rad, s */
} wb_params;

typedef struct {
    wb_real theta_m;                   /* the encoder's motor angle, rad */
#if WB_SENSORS == 0
    wb_real Theta[WB_N];         /* the mass angles as measured, rad */
#endif
#if WB_HAS_ROOT_STRAIN
    wb_real root_strain;   /* the root moment C_t of (3) from a calibrated strain gauge, the design's torque unit */
#endif
#if WB_HAS_TIP_ACCELERATION
    wb_real tip_acceleration;   /* the tip's angular acceleration, rad/s^2 (of Theta_n) */
#endif
} wb_inputs;

typedef struct {
    wb_real current;   /* the current to command, after the amplifier's limit, A (0 after a fault) */
    wb_real command;   /* before the limit, A */
    wb_real theta_mr;  /* the held motor reference, rad */
    wb_real estimate;  /* the payload estimate so far (0 before any motion: estimate_valid 0) */
    int estimate_valid;
    int estimate_refused;    /* 1: the estimate at the tuning tick was outside the stated range: the nominal tuning kept */
    int fault;               /* WB_OK, or why the controller stopped (latched until wb_reset) */
} wb_outputs;

typedef struct {
    const wb_params *p;
    long k;                  /* base ticks done */
    int phase, pos;          /* k mod ko, k mod fit */
    wb_real Th_e[WB_N], th_e;   /* the estimator's low-passed inputs */
    wb_real tip_hist[WB_FIT_MAX], force_hist[WB_FIT_MAX], sums[5];
    wb_real Th_prev[WB_N], th_m_prev;
    wb_real outer_line[WB_OUTER_DELAY + 1], theta_mr;
    wb_real ctl[2], inner_line[WB_INNER_DELAY + 1], pdst[2];
    wb_real est_at, use_m, gain[2 * WB_N];
    wb_real qp3[WB_QP_N > 0 ? WB_QP_N : 1];  /* phase 3's QP commands, one per outer period */
    int qp_status, qp_steps;  /* the re-solve: 1 solved (its steps), -1 failed (the nominal commands kept), 0 not run */
    wb_inputs origin;   /* the sensors at init: subtracted from every reading */
    wb_real th_in_prev; /* the last theta_m read (the jump check) */
    int fault, estimate_refused;
    wb_real xh[WB_D], i_prev;  /* the Kalman filter's prediction of the arm, the current applied last tick */
    /* the generator of run-time moves: at reference index gen_i = k + lead */
    long gen_i, gen_j, gen_ticks[WB_GEN_PIECES + 1];  /* ticks into the running move; its pieces' starts, then its end */
    int gen_running, gen_piece, gen_pieces;
    wb_real gen_top[WB_GEN_PIECES], gen_u, gen_goal;  /* the top derivative per piece, now; the goal */
    wb_real gen_c[WB_GEN_R], gen_x[WB_GEN_M];  /* the profile's Taylor state, the filters' states */
    wb_real ring[WB_RING][WB_REF_W];  /* the references by index mod RING */
#if WB_QP_N > 0
    wb_qp_work qp;      /* the QP feedforward's workspace */
#endif
} wb_state;

/* first: the sensors at power-up, taken as the origin (NULL: their own zero) */
void wb_init(wb_state *s, const wb_params *p, const wb_inputs *first);
void wb_step(wb_state *s, const wb_inputs *in, wb_outputs *out);
/* clear a fault: the controller starts again, at rest, from the sensors as they read now */
void wb_reset(wb_state *s, const wb_inputs *now);
/* a move commanded at run time (params with online = 1): from rest at the last goal (0 at init: the origin)
   to goal_rad (from the origin, |goal| <= half the angles' fault range) in move_time_s (0 < T <= MOVE_TIME_MAX;
   rounded to the outer grid as the design's profile is). It starts on the next step: that tick's outer sample
   reads P_p(0). Refused, with nothing changed, while a move runs (WB_MOVE_BUSY: one at a time, not
   queued), after a fault, or for a bad goal or time; WB_MOVE_TABLES for a scenario that plays tables. */
int wb_move(wb_state *s, double goal_rad, double move_time_s);
/* stop now: the profile holds where it is (its velocity and acceleration dropped to 0 at once: a stop, not
   a smooth motion) and the controller holds there; nothing if no move runs */
void wb_hold(wb_state *s);
/* 1 while a move runs */
int wb_moving(const wb_state *s);
/* issue the scenario's own moves due at this tick (p->move_tick): the replay harness's; an application
   calls wb_move itself. Returns the last wb_move's code (0 if none was due). */
int wb_play_scenario(wb_state *s);

/* each scenario's parameters, by name (the X-macro WB_SCENARIOS of wb_config.h; '-' written '_') */
#define WB_DECLARE_SCENARIO(cname, name) extern const wb_params wb_scenario_##cname;
WB_SCENARIOS(WB_DECLARE_SCENARIO)
#undef WB_DECLARE_SCENARIO
/* by the scenario's name; NULL if none */
const wb_params *wb_scenario(const char *name);
#endif
