/*
 * arm_parameters.h -- the rule on the arm's parameters that its variable table cannot say, shared by the
 * native arms (planar_arm.c, planar_arm_linear.c) as plant_fmu.parameters.ArmParameters.validate is by
 * their Python twins.
 *
 * Part of planar-arm-cosim. It reads the slots R_m1, R_m2, R_payload and the
 * constant MODEL_MAX_PAYLOAD_RATIO of the model's model_config.h (PLANAR_ARM_C_CONSTANTS). Header only,
 * so that it adds no source file to the FMUs' modelDescription.
 */
#ifndef ARMCOSIM_ARM_PARAMETERS_H
#define ARMCOSIM_ARM_PARAMETERS_H

#include "model.h"

/* payload <= MAX_PAYLOAD_RATIO (m1 + m2): STATUS_OK, else STATUS_ERROR with the bound logged (fmu_fail) */
static inline Status arm_check_payload(Instance *c) {
    const FmuState *s = fmu_state(c);
    const double max_payload = MODEL_MAX_PAYLOAD_RATIO * (s->r[R_m1] + s->r[R_m2]);
    if (s->r[R_payload] > max_payload) {
        char ratio[40], bound[40], value[40];
        return fmu_fail(c, "payload must be at most %s (m1 + m2) = %s kg, got %s kg",
                        fmu_format_real(ratio, MODEL_MAX_PAYLOAD_RATIO), fmu_format_real(bound, max_payload),
                        fmu_format_real(value, s->r[R_payload]));
    }
    return STATUS_OK;
}

#endif
