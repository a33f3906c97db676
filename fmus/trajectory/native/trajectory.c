/* trajectory.c: transcribes auvmslib/trajectory.py (Blend.at, Arc.at, _at_rest, _loop,
   TrajectorySettings.__post_init__, Trajectory.__init__, desired_values); the segments and
   constants come from it through auvms_generated.h. */
#include <math.h>
#include <stdio.h>

#include "parameters.h"
#include "pymath.h"
#include "trajectory.h"

void blend_at(const Blend *blend, double s, double values[6])
{
    const double T = SEGMENT_DURATION;
    const double shape = 3.0 * py_pow(s, 2.0) / py_pow(T, 2.0)
                         - 2.0 * py_pow(s, 3.0) / py_pow(T, 3.0);
    const double rate = 6.0 * s / py_pow(T, 2.0) - 6.0 * py_pow(s, 2.0) / py_pow(T, 3.0);
    const double curvature = 6.0 / py_pow(T, 2.0) - 12.0 * s / py_pow(T, 3.0);
    const double x0 = blend->start[0], y0 = blend->start[1];
    const double dx = blend->displacement[0], dy = blend->displacement[1];
    values[0] = x0 + shape * dx;
    values[1] = y0 + shape * dy;
    values[2] = rate * dx;
    values[3] = rate * dy;
    values[4] = curvature * dx;
    values[5] = curvature * dy;
}

void arc_at(const Arc *arc, double s, double values[6])
{
    const double angle = py_radians(arc->start_angle_deg + arc->rate_deg * s);
    const double omega = py_radians(arc->rate_deg);
    const double c = cos(angle), sn = sin(angle);
    const double speed = arc->radius * omega, centripetal = -arc->radius * py_pow(omega, 2.0);
    values[0] = arc->centre[0] + arc->radius * c;
    values[1] = arc->centre[1] + arc->radius * sn;
    values[2] = speed * -sn;
    values[3] = speed * c;
    values[4] = centripetal * c;
    values[5] = centripetal * sn;
}

/* _at_rest */
static void at_rest(double x, double y, double values[6])
{
    values[0] = x;
    values[1] = y;
    values[2] = values[3] = values[4] = values[5] = 0.0;
}

/* bisect.bisect_right over the segments' start times (NaN goes to the end, as in Python). */
static int bisect_right_start_times(double x)
{
    int lo = 0, hi = LOOP_SEGMENT_COUNT;
    while (lo < hi) {
        const int mid = (lo + hi) / 2;
        if (x < LOOP_SEGMENTS[mid].start_time) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    return lo;
}

void loop_at(double t, double values[6])
{
    const LoopSegment *segment;
    if (t < -JOINT_TOLERANCE) {
        const Blend *first = &LOOP_SEGMENTS[0].blend;
        at_rest(first->start[0], first->start[1], values);
        return;
    }
    if (t >= LOOP_END_TIME - JOINT_TOLERANCE) {
        const Blend *last = &LOOP_SEGMENTS[LOOP_SEGMENT_COUNT - 1].blend;
        at_rest(last->start[0] + last->displacement[0], last->start[1] + last->displacement[1],
                values);
        return;
    }
    segment = &LOOP_SEGMENTS[bisect_right_start_times(t + JOINT_TOLERANCE) - 1];
    if (segment->kind == LOOP_BLEND) {
        blend_at(&segment->blend, t - segment->start_time, values);
    } else {
        arc_at(&segment->arc, t - segment->start_time, values);
    }
}

int trajectory_init(Trajectory *t, const TrajectorySettings *settings,
                    char message[AUVMS_MESSAGE_SIZE])
{
    const TrajectorySettings *s = settings;
    if (s->profile != PROFILE_LOOP && s->profile != PROFILE_CIRCLE
        && s->profile != PROFILE_SETPOINT) {
        snprintf(message, AUVMS_MESSAGE_SIZE,
                 "parameter profile = %d is invalid: it must be one of %d (paper loop), "
                 "%d (circle), %d (set point)", s->profile, PROFILE_LOOP, PROFILE_CIRCLE,
                 PROFILE_SETPOINT);
        return 0;
    }
    if (!validate_fields(settings, TRAJECTORY_SETTINGS_FIELDS, TRAJECTORY_SETTINGS_FIELD_COUNT,
                         message)) {
        return 0;
    }
    t->settings = *settings;
    t->circle.centre[0] = s->circle_centre_x;
    t->circle.centre[1] = s->circle_centre_y;
    t->circle.radius = s->circle_radius;
    t->circle.start_angle_deg = 0.0;
    t->circle.rate_deg = 360.0 / s->circle_period;
    return 1;
}

void trajectory_desired(const Trajectory *t, double time, double values[6])
{
    switch (t->settings.profile) {
    case PROFILE_LOOP:
        loop_at(time, values);
        break;
    case PROFILE_CIRCLE:
        arc_at(&t->circle, time, values);
        break;
    default:
        at_rest(t->settings.setpoint_x, t->settings.setpoint_y, values);
        break;
    }
}
