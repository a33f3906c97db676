/* lag.h: one classic RK4 sub-step h of first-order lags x' = (target - x) / T in closed form;
   transcribes auvmslib.plant.LagRk4 (its docstring derives the weights).

   With a = h / T, stage i of a lag towards a constant target c is c - (c - x) gaps[i] and
   the new value c - (c - x) gap; a lag towards targets y_i that change from stage to stage
   ends at weights[0] x + sum_i weights[i] y_i. T = 0: no lag (the state stays). */
#ifndef AUVMS_LAG_H
#define AUVMS_LAG_H

typedef struct LagRk4 {
    int active;          /* time constant > 0 */
    double gaps[4];
    double gap;
    double weights[5];   /* of (x, y_1, y_2, y_3, y_4) */
} LagRk4;

/* LagRk4.__init__ for time constant T and sub-step h. */
void lag_rk4_init(LagRk4 *lag, double time_constant, double h);

/* LagRk4.advance: the count lag states after the sub-step towards constant targets. */
void lag_advance(const LagRk4 *lag, const double *state, const double *target, int count,
                 double *result);

/* LagRk4.advance_tracking: the count lag states after the sub-step towards the targets at
   the four RK4 stages, stage_targets[i * count + j] for stage i and lag j. */
void lag_advance_tracking(const LagRk4 *lag, const double *state, const double *stage_targets,
                          int count, double *result);

#endif /* AUVMS_LAG_H */
