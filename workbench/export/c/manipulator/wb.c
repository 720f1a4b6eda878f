/* wb.c: state, init and step around the casadi-generated law (wb_law.c). workbench's fixed source (in
 * workbench/export/c/manipulator/) written with the prefix "wb", here replaced. Do not edit. */
#include <math.h>
#include <string.h>
#include "wb.h"

int wb_law(const wb_real **arg, wb_real **res, long long int *iw, wb_real *w, int mem);
int wb_start(const wb_real **arg, wb_real **res, long long int *iw, wb_real *w, int mem);

void wb_init(wb_state *s, const wb_params *p) {
    memset(s, 0, sizeof *s);
    s->p = p;
}

void wb_reset(wb_state *s) { wb_init(s, s->p); }

static int check(const wb_state *s, const wb_inputs *in) {
    const wb_params *p = s->p;
    int j;
    for (j = 0; j < 3; j++) if (!isfinite(in->q[j]) || !isfinite(in->dq[j])) return WB_FAULT_NOT_FINITE;
    for (j = 0; j < 3; j++)
        if (fabs((double)in->q[j]) > (double)p->q_range || fabs((double)in->dq[j]) > (double)p->dq_max) return WB_FAULT_RANGE;
    if (s->k > 0)
        for (j = 0; j < 3; j++)
            if (fabs((double)(in->q[j] - s->q_prev[j])) > (double)p->dq_max * WB_PERIOD) return WB_FAULT_JUMP;
    return WB_OK;
}

void wb_step(wb_state *s, const wb_inputs *in, wb_outputs *out) {
    const wb_params *p = s->p;
    const wb_real *ref = p->ref + WB_NREF * (s->k < p->L ? s->k : p->L - 1);
    wb_real x[6], a_next[21], zm_next[6], T[3];
    const wb_real *arg[5];
    wb_real *res[3];
    int j;
    if (!s->fault) s->fault = check(s, in);
    if (s->fault) { for (j = 0; j < 3; j++) out->torque[j] = 0; out->fault = s->fault; return; }
    for (j = 0; j < 3; j++) s->q_prev[j] = in->q[j];
    for (j = 0; j < 3; j++) { x[j] = in->q[j]; x[3 + j] = in->dq[j]; }
    if (s->k == 0) {  /* the model starts where the arm does (e = 0): dr_s, d(dr_s)/dt in the unit u */
        wb_real z0[6];
        arg[0] = x; arg[1] = ref; res[0] = z0;
        wb_start(arg, res, s->iw, s->w, 0);
        for (j = 0; j < 6; j++) s->zm[j] = z0[j] / p->par[1];
    }
    arg[0] = x; arg[1] = s->a; arg[2] = s->zm; arg[3] = ref; arg[4] = p->par;
    res[0] = T; res[1] = a_next; res[2] = zm_next;
    wb_law(arg, res, s->iw, s->w, 0);
    for (j = 0; j < 3; j++)
        if (!isfinite(T[j])) {  /* never a NaN to the drives */
            s->fault = WB_FAULT_NUMERIC;
            for (j = 0; j < 3; j++) out->torque[j] = 0;
            out->fault = s->fault;
            return;
        }
    for (j = 0; j < 3; j++) out->torque[j] = T[j] < -p->torque_limit[j] ? -p->torque_limit[j] : (T[j] > p->torque_limit[j] ? p->torque_limit[j] : T[j]);
    out->fault = WB_OK;
    memcpy(s->a, a_next, sizeof a_next);
    memcpy(s->zm, zm_next, sizeof zm_next);
    s->k += 1;
}

/* the scenarios of wb_config.h's WB_SCENARIOS, by name */
const wb_params *wb_scenario(const char *name) {
#define WB_FIND_SCENARIO(cname, sname) if (strcmp(name, sname) == 0) return &wb_scenario_##cname;
    WB_SCENARIOS(WB_FIND_SCENARIO)
#undef WB_FIND_SCENARIO
    return 0;
}
