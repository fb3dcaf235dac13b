/* Drives one character state along a figure-eight through the C ABI and writes every frame's
 * results, for comparison with the Python Solver (tests/test_ffi.py).
 *
 *   figure8 DATABASE CHARACTER RIG_SETTINGS_JSON SETTINGS_JSON OUT [FRAMES]
 *
 * The database is read into memory and loaded from the bytes (as a game loads an asset); the
 * character is a BVH or glTF file; the rig (the database retargeted onto the character once)
 * takes RIG_SETTINGS_JSON, the settings every character of it shares, and the state made on it
 * SETTINGS_JSON, the character's own ("{}" for the defaults). Each effector traces a figure-eight 24 cm wide and 16 cm tall about where it starts
 * (in the world's x and up axes), a phase of its own. OUT (little-endian): "PFF8", then uint32
 * version 1, frames, joints, effectors; then per frame, as doubles: the targets (3 per
 * effector), local rotations (4 per joint), world transforms (7 per joint), residuals (1 per
 * effector) and the step report (iterations, residual_cm, reached, candidates,
 * orientation_error_deg, look_at_error_deg). */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "posefield.h"

/* Prints the call's error and exits when it failed. */
static void check(PosefieldStatus status, const char *what) {
    if (status == POSEFIELD_STATUS_OK) return;
    char message[1024];
    posefield_last_error_message(message, sizeof message, NULL);
    fprintf(stderr, "%s: %s: %s\n", what, posefield_status_name(status), message);
    exit(1);
}

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(1); }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *bytes = malloc((size_t)size);
    if (!bytes || fread(bytes, 1, (size_t)size, f) != (size_t)size) { perror(path); exit(1); }
    fclose(f);
    *len = (size_t)size;
    return bytes;
}

static void put(FILE *out, const double *values, size_t n) {
    if (fwrite(values, sizeof(double), n, out) != n) { perror("write"); exit(1); }
}

/* The targets of frame `f` of `frames`: each effector's start plus its figure-eight. */
static void figure_eight(const double *start, size_t effectors, size_t f, size_t frames,
                         double cm_per_unit, int up, double *targets) {
    double t = 6.283185307179586 * (double)f / (double)frames;
    for (size_t k = 0; k < effectors; k++) {
        double phase = t + (double)k;
        memcpy(&targets[3 * k], &start[3 * k], 3 * sizeof(double));
        targets[3 * k] += 12.0 * sin(phase) / cm_per_unit;
        targets[3 * k + up] += 8.0 * sin(2.0 * phase) / cm_per_unit;
    }
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s DATABASE CHARACTER RIG_SETTINGS_JSON SETTINGS_JSON OUT [FRAMES]\n", argv[0]);
        return 2;
    }
    const char *out_path = argv[5];
    size_t frames = argc > 6 ? (size_t)atoi(argv[6]) : 90, len = 0;
    unsigned char *bytes = read_file(argv[1], &len);
    PosefieldDatabase *db = NULL;
    PosefieldCharacter *character = NULL;
    PosefieldRig *rig = NULL;
    PosefieldStates *state = NULL;
    check(posefield_database_from_bytes(bytes, len, &db), "database");
    free(bytes);
    check(posefield_character_load(argv[2], NULL, &character), "character");
    check(posefield_rig_new(db, character, argv[3], &rig), "rig");
    check(posefield_states_new(rig, "apf", argv[4], 1, 0, &state), "state");

    size_t joints = 0, effectors = 0;
    double cm_per_unit = 1.0;
    uint32_t up = 0;
    check(posefield_rig_sizes(rig, &joints, &effectors), "sizes");
    check(posefield_character_cm_per_unit(character, &cm_per_unit), "units");
    check(posefield_character_up_axis(character, &up), "up");
    double *start = malloc(3 * effectors * sizeof(double));
    double *targets = malloc(3 * effectors * sizeof(double));
    double *rotations = malloc(4 * joints * sizeof(double));
    double *transforms = malloc(7 * joints * sizeof(double));
    double *residuals = malloc(effectors * sizeof(double));
    check(posefield_states_effector_positions(state, 0, start, 3 * effectors), "start");

    FILE *out = fopen(out_path, "wb");
    if (!out) { perror(out_path); return 1; }
    uint32_t header[4] = {1, (uint32_t)frames, (uint32_t)joints, (uint32_t)effectors};
    fwrite("PFF8", 1, 4, out);
    fwrite(header, sizeof header, 1, out);
    for (size_t f = 0; f < frames; f++) {
        PosefieldStepReport r;
        figure_eight(start, effectors, f, frames, cm_per_unit, up == POSEFIELD_UP_AXIS_Z ? 2 : 1, targets);
        check(posefield_states_step(state, targets, 3 * effectors, NULL, 0, 1.0, NULL, 0, POSEFIELD_ROOT_KEEP, NULL, 0),
              "step");
        check(posefield_states_reports(state, 0, &r, 1), "report");
        check(posefield_states_rotations(state, 0, rotations, 4 * joints), "rotations");
        check(posefield_states_transforms(state, 0, POSEFIELD_SPACE_WORLD, transforms, 7 * joints), "transforms");
        check(posefield_states_residuals(state, 0, residuals, effectors), "residuals");
        double report[6] = {(double)r.iterations, r.residual_cm, (double)r.reached, (double)r.candidates,
                            r.orientation_error_deg, r.look_at_error_deg};
        put(out, targets, 3 * effectors);
        put(out, rotations, 4 * joints);
        put(out, transforms, 7 * joints);
        put(out, residuals, effectors);
        put(out, report, 6);
    }
    if (fclose(out) != 0) { perror(out_path); return 1; }
    free(start); free(targets); free(rotations); free(transforms); free(residuals);
    check(posefield_states_free(state), "free state");
    check(posefield_rig_free(rig), "free rig");
    check(posefield_character_free(character), "free character");
    check(posefield_database_free(db), "free database");
    printf("%zu frames, %zu joints, %zu effector(s) -> %s\n", frames, joints, effectors, out_path);
    return 0;
}
