/* parameters.c: transcribes auvmslib/parameters.py (derived geometry, scaled, the checks). */
#include <math.h>
#include <stdio.h>

#include "parameters.h"
#include "pymath.h"

void link_inertias(const PlantParameters *p, double inertias[2])
{
    inertias[0] = p->m1 * (3.0 * py_pow(p->r1, 2.0) + py_pow(p->l1, 2.0)) / 12.0;
    inertias[1] = p->m2 * (3.0 * py_pow(p->r2, 2.0) + py_pow(p->l2, 2.0)) / 12.0;
}

void link_added_masses(const PlantParameters *p, double masses[2])
{
    masses[0] = p->Ca1 * p->rho * PY_PI * py_pow(p->r1, 2.0) * p->l1;
    masses[1] = p->Ca2 * p->rho * PY_PI * py_pow(p->r2, 2.0) * p->l2;
}

void link_added_inertias(const PlantParameters *p, double inertias[2])
{
    inertias[0] = p->Ca1 * p->rho * PY_PI * py_pow(p->r1, 2.0) * py_pow(p->l1, 3.0) / 12.0;
    inertias[1] = p->Ca2 * p->rho * PY_PI * py_pow(p->r2, 2.0) * py_pow(p->l2, 3.0) / 12.0;
}

PlantParameters scaled_parameters(const PlantParameters *p, double factor)
{
    /* rho enters only the links' added mass and drag (m1, m2 are parameters of their own),
       so scaling it scales exactly those. */
    PlantParameters s = *p;
    s.rho = p->rho * factor;
    s.m_v = p->m_v * factor;
    s.Iz_v = p->Iz_v * factor;
    s.X_udot = p->X_udot * factor;
    s.Y_vdot = p->Y_vdot * factor;
    s.N_rdot = p->N_rdot * factor;
    s.X_u = p->X_u * factor;
    s.Y_v = p->Y_v * factor;
    s.N_r = p->N_r * factor;
    s.X_uu = p->X_uu * factor;
    s.Y_vv = p->Y_vv * factor;
    s.N_rr = p->N_rr * factor;
    s.m1 = p->m1 * factor;
    s.m2 = p->m2 * factor;
    return s;
}

const char *requirement_text(AuvmsRequirement requirement)
{
    switch (requirement) {
    case AUVMS_POSITIVE: return REQUIREMENT_TEXT_POSITIVE;
    case AUVMS_NONNEGATIVE: return REQUIREMENT_TEXT_NONNEGATIVE;
    default: return REQUIREMENT_TEXT_FINITE;
    }
}

/* ParameterError's message. */
static void parameter_error(const char *name, double value, const char *requirement,
                            char message[AUVMS_MESSAGE_SIZE])
{
    char text[PY_REPR_SIZE];
    snprintf(message, AUVMS_MESSAGE_SIZE, "parameter %s = %s is invalid: it must be %s", name,
             py_repr(value, text), requirement);
}

int check_value(const char *name, double value, AuvmsRequirement requirement,
                char message[AUVMS_MESSAGE_SIZE])
{
    int ok = isfinite(value);
    if (ok && requirement == AUVMS_POSITIVE) {
        ok = value > 0;
    } else if (ok && requirement == AUVMS_NONNEGATIVE) {
        ok = value >= 0;
    }
    if (!ok) parameter_error(name, value, requirement_text(requirement), message);
    return ok;
}

int validate_fields(const void *settings, const AuvmsField *fields, size_t count,
                    char message[AUVMS_MESSAGE_SIZE])
{
    size_t i;
    for (i = 0; i < count; i++) {
        const AuvmsField *f = &fields[i];
        if (f->kind == AUVMS_REAL) {
            const double value = *(const double *)((const char *)settings + f->offset);
            if (!check_value(f->name, value, f->requirement, message)) return 0;
        }
    }
    return 1;
}

int validate_parameters(const PlantParameters *p, char message[AUVMS_MESSAGE_SIZE])
{
    const struct { const char *name; double value; } derivatives[] = {
        {"X_udot", p->X_udot}, {"Y_vdot", p->Y_vdot}, {"N_rdot", p->N_rdot},
        {"X_u", p->X_u}, {"Y_v", p->Y_v}, {"N_r", p->N_r},
        {"X_uu", p->X_uu}, {"Y_vv", p->Y_vv}, {"N_rr", p->N_rr}};
    size_t i;
    if (!validate_fields(p, PLANT_PARAMETERS_FIELDS, PLANT_PARAMETERS_FIELD_COUNT, message)) {
        return 0;
    }
    for (i = 0; i < sizeof derivatives / sizeof derivatives[0]; i++) {
        if (derivatives[i].value > 0) {
            parameter_error(derivatives[i].name, derivatives[i].value, PASSIVE_SIGNS, message);
            return 0;
        }
    }
    if (p->thruster_x == 0 && p->thruster_y == 0) {
        parameter_error("thruster_y", p->thruster_y, NO_YAW_LEVER, message);
        return 0;
    }
    return 1;
}
