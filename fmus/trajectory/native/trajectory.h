/* trajectory.h: desired end-effector motion in the inertial frame, the paper's loop
   (eqs. 47-48 as corrected, six 30 s segments of LOOP_SEGMENTS), a circle or a set point;
   transcribes auvmslib/trajectory.py. Segments are half-open intervals [start, end); a
   time within JOINT_TOLERANCE of a joint counts as the joint. */
#ifndef AUVMS_TRAJECTORY_H
#define AUVMS_TRAJECTORY_H

#include "auvms_generated.h"

/* Trajectory: the desired motion of one profile. */
typedef struct Trajectory {
    TrajectorySettings settings;
    Arc circle;  /* profile PROFILE_CIRCLE: at angle 0 at t = 0, counter-clockwise */
} Trajectory;

/* TrajectorySettings.__post_init__ and Trajectory.__init__: 1, or 0 with the
   ParameterError's message (a profile that is none of Profile, a Real out of range). */
int trajectory_init(Trajectory *t, const TrajectorySettings *settings,
                    char message[AUVMS_MESSAGE_SIZE]);

/* Blend.at and Arc.at: (xd, yd, vxd, vyd, axd, ayd) s seconds after the segment's start. */
void blend_at(const Blend *blend, double s, double values[6]);
void arc_at(const Arc *arc, double s, double values[6]);

/* _loop: the paper's loop at time t, its start point before 0, its end point from 180 s. */
void loop_at(double t, double values[6]);

/* Trajectory.desired_values: (xd, yd, vxd, vyd, axd, ayd) at time t [s]. */
void trajectory_desired(const Trajectory *t, double time, double values[6]);

#endif /* AUVMS_TRAJECTORY_H */
