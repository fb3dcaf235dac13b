/* Bad input through the C ABI: null handles, wrong lengths, NaN, a truncated database, a character
 * without hands, a handle used after it was freed. Each is a status and a message, never a crash,
 * and a failed step leaves the state as it was. Run under valgrind by tests/test_ffi.py.
 *
 *   test_bad_input DATABASE CHARACTER */

#include <math.h>
#include <stdlib.h>

#include "check.h"

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(2); }
    fseek(f, 0, SEEK_END);
    *len = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *bytes = malloc(*len);
    if (!bytes || fread(bytes, 1, *len, f) != *len) { perror(path); exit(2); }
    fclose(f);
    return bytes;
}

/* One step of `state` toward `target` (3 doubles), with `weight` as its orientation weight. */
static PosefieldStatus step(PosefieldStates *state, const double *target, size_t len, double weight) {
    return posefield_states_step(state, target, len, NULL, 0, weight, NULL, 0, POSEFIELD_ROOT_KEEP, NULL, 0);
}

/* One step with the root given (`root_len` numbers) or an unknown `mode`. */
static PosefieldStatus step_rooted(PosefieldStates *state, const double *target, uint32_t mode, const double *root,
                                   size_t root_len) {
    return posefield_states_step(state, target, 3, NULL, 0, 1.0, NULL, 0, mode, root, root_len);
}

static void null_handles(void) {
    size_t n = 0;
    double target[3] = {0, 100, 0};
    PosefieldRig *rig = NULL;
    PosefieldStates *state = NULL;
    EXPECT(step(NULL, target, 3, 1.0), POSEFIELD_STATUS_NULL_POINTER, "states is null");
    EXPECT(posefield_states_sizes(NULL, &n, NULL, NULL), POSEFIELD_STATUS_NULL_POINTER, "states is null");
    EXPECT(posefield_rig_sizes(NULL, &n, NULL), POSEFIELD_STATUS_NULL_POINTER, "rig is null");
    EXPECT(posefield_database_pose_count(NULL, &n), POSEFIELD_STATUS_NULL_POINTER, "db is null");
    EXPECT(posefield_rig_new(NULL, NULL, NULL, &rig), POSEFIELD_STATUS_NULL_POINTER, "db is null");
    EXPECT(posefield_states_new(NULL, "apf", NULL, 1, 0, &state), POSEFIELD_STATUS_NULL_POINTER, "rig is null");
    EXPECT(posefield_character_load(NULL, NULL, NULL), POSEFIELD_STATUS_NULL_POINTER, "out is null");
    EXPECT_OK(posefield_states_free(NULL));
    EXPECT_OK(posefield_rig_free(NULL));
    EXPECT_TRUE(rig == NULL && state == NULL);
}

/* Wrong counts and NaN: a status each, and the state's pose exactly as it was. */
static void wrong_lengths_and_nan(PosefieldDatabase *db) {
    PosefieldRig *rig = NULL;
    PosefieldStates *state = NULL;
    EXPECT_OK(posefield_rig_new(db, NULL, NULL, &rig));
    EXPECT_OK(posefield_states_new(rig, "apf", NULL, 1, 0, &state));
    size_t joints = 0;
    EXPECT_OK(posefield_rig_sizes(rig, &joints, NULL));
    double hand[3], six[6] = {0}, small[4];
    EXPECT_OK(posefield_states_effector_positions(state, 0, hand, 3));
    double target[3] = {hand[0] + 5, hand[1] + 5, hand[2]};
    EXPECT_OK(step(state, target, 3, 1.0));
    double *before = malloc(4 * joints * sizeof(double)), *after = malloc(4 * joints * sizeof(double));
    EXPECT_OK(posefield_states_rotations(state, 0, before, 4 * joints));

    EXPECT(step(state, six, 6, 1.0), POSEFIELD_STATUS_WRONG_LENGTH, "targets: 6 given, 3");
    EXPECT(step(state, NULL, 3, 1.0), POSEFIELD_STATUS_NULL_POINTER, "targets (of length 3) is null");
    double nan[3] = {NAN, 0, 0}, inf[3] = {0, INFINITY, 0};
    EXPECT(step(state, nan, 3, 1.0), POSEFIELD_STATUS_INVALID_ARGUMENT, "target must be finite");
    EXPECT(step(state, inf, 3, 1.0), POSEFIELD_STATUS_INVALID_ARGUMENT, "target must be finite");
    /* A NaN or infinite orientation weight is refused, with or without an orientation. */
    const char *weight = "orientation_weight must be finite and non-negative";
    EXPECT(step(state, target, 3, NAN), POSEFIELD_STATUS_INVALID_ARGUMENT, weight);
    EXPECT(step(state, target, 3, INFINITY), POSEFIELD_STATUS_INVALID_ARGUMENT, weight);
    double up[4] = {0, 0, 0, 1};
    EXPECT(posefield_states_step(state, target, 3, up, 4, NAN, NULL, 0, POSEFIELD_ROOT_KEEP, NULL, 0),
           POSEFIELD_STATUS_INVALID_ARGUMENT, weight);
    double nan_root[7] = {0, 0, 0, NAN, 0, 0, 1};
    EXPECT(step_rooted(state, target, POSEFIELD_ROOT_GIVEN, nan_root, 7), POSEFIELD_STATUS_INVALID_ARGUMENT,
           "root rotation must be a finite");
    EXPECT(step_rooted(state, target, POSEFIELD_ROOT_GIVEN, nan_root, 6), POSEFIELD_STATUS_WRONG_LENGTH,
           "roots: 6 given");
    EXPECT(step_rooted(state, target, 99, NULL, 0), POSEFIELD_STATUS_INVALID_ARGUMENT, "root_mode 99 unknown");
    EXPECT(posefield_states_rotations(state, 0, small, 4), POSEFIELD_STATUS_WRONG_LENGTH, "out: 4 given");
    EXPECT(posefield_states_rotations(state, 1, small, 4), POSEFIELD_STATUS_INVALID_ARGUMENT, "state 1 out of range");
    EXPECT(posefield_states_transforms(state, 0, 7, small, 4), POSEFIELD_STATUS_INVALID_ARGUMENT, "space 7 unknown");
    char name[2];
    EXPECT(posefield_rig_effector_name(rig, 0, name, sizeof name, NULL), POSEFIELD_STATUS_WRONG_LENGTH, "NUL included");
    EXPECT(posefield_states_new(rig, "fastest", NULL, 1, 0, &(PosefieldStates *){NULL}),
           POSEFIELD_STATUS_INVALID_ARGUMENT, "methods are: apf, dls, nearest");
    EXPECT(posefield_states_new(rig, NULL, "{\"max_iteratons\": 3}", 1, 0, &(PosefieldStates *){NULL}),
           POSEFIELD_STATUS_INVALID_ARGUMENT, "max_iteratons");
    /* A setting given to the wrong owner says which one it belongs to. */
    EXPECT(posefield_states_new(rig, NULL, "{\"full_body\": true}", 1, 0, &(PosefieldStates *){NULL}),
           POSEFIELD_STATUS_INVALID_ARGUMENT, "full_body cannot change per character");
    EXPECT(posefield_rig_new(db, NULL, "{\"max_iterations\": 3}", &(PosefieldRig *){NULL}),
           POSEFIELD_STATUS_INVALID_ARGUMENT, "setting max_iterations is each character's own");

    EXPECT_OK(posefield_states_rotations(state, 0, after, 4 * joints));
    EXPECT_TRUE(memcmp(before, after, 4 * joints * sizeof(double)) == 0);
    free(before);
    free(after);
    EXPECT_OK(posefield_states_free(state));
    EXPECT_OK(posefield_rig_free(rig));
}

static void truncated_database(const char *path) {
    size_t len = 0;
    unsigned char *bytes = read_file(path, &len);
    PosefieldDatabase *db = (PosefieldDatabase *)bytes; /* a stale value the call must clear */
    EXPECT(posefield_database_from_bytes(bytes, len / 2, &db), POSEFIELD_STATUS_DATABASE, "truncated or corrupted");
    EXPECT_TRUE(db == NULL);
    EXPECT(posefield_database_from_bytes(bytes, 10, &db), POSEFIELD_STATUS_DATABASE, "not a pose database");
    free(bytes);
    EXPECT(posefield_database_load("/nonexistent/poses.pfdb", &db), POSEFIELD_STATUS_IO, "/nonexistent/poses.pfdb");
}

/* An engine's joint table of a body with legs, spine and head but no arms. */
static void character_without_hands(PosefieldDatabase *db) {
    const char *names[] = {"Hips", "Spine", "Chest", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot",
                           "RightUpLeg", "RightLeg", "RightFoot"};
    int32_t parents[] = {-1, 0, 1, 2, 3, 0, 5, 6, 0, 8, 9};
    double offsets[] = {0, 100, 0, 0, 10, 0, 0, 15, 0, 0, 20, 0, 0, 10, 0, 10, -5, 0,
                        0, -45, 0, 0, -40, 0, -10, -5, 0, 0, -45, 0, 0, -40, 0};
    PosefieldCharacter *character = NULL;
    PosefieldRig *rig = NULL;
    EXPECT(posefield_character_from_joints(names, parents, 11, offsets, 30, "cm", "y", NULL, &character),
           POSEFIELD_STATUS_WRONG_LENGTH, "offsets: 30 given, 3 per joint: 33 expected");
    EXPECT_OK(posefield_character_from_joints(names, parents, 11, offsets, 33, "cm", "y", NULL, &character));
    int32_t hand = 0;
    EXPECT_OK(posefield_character_role_joint(character, "right_hand", &hand));
    EXPECT_TRUE(hand == -1);
    EXPECT(posefield_rig_new(db, character, NULL, &rig), POSEFIELD_STATUS_RIG, "right_hand");
    EXPECT_TRUE(rig == NULL);
    EXPECT_OK(posefield_character_free(character));
}

static void use_after_free(PosefieldDatabase *db, const char *character_path) {
    PosefieldCharacter *character = NULL;
    PosefieldRig *rig = NULL;
    PosefieldStates *state = NULL;
    EXPECT_OK(posefield_character_load(character_path, NULL, &character));
    EXPECT_OK(posefield_rig_new(db, character, NULL, &rig));
    EXPECT_OK(posefield_character_free(character)); /* the rig keeps what it needs */
    EXPECT_OK(posefield_states_new(rig, "apf", NULL, 1, 0, &state));
    EXPECT_OK(posefield_rig_free(rig)); /* and so does the state */
    size_t joints = 0;
    EXPECT_OK(posefield_states_sizes(state, NULL, &joints, NULL));
    EXPECT_TRUE(joints > 50);
    EXPECT(posefield_character_joint_count(character, &joints), POSEFIELD_STATUS_INVALID_HANDLE, "freed already");
    EXPECT(posefield_rig_sizes(rig, &joints, NULL), POSEFIELD_STATUS_INVALID_HANDLE, "freed already");
    EXPECT_OK(posefield_states_free(state));
    double target[3] = {0, 100, 0};
    EXPECT(step(state, target, 3, 1.0), POSEFIELD_STATUS_INVALID_HANDLE, "freed already");
    EXPECT(posefield_states_free(state), POSEFIELD_STATUS_INVALID_HANDLE, "freed already");
    EXPECT(posefield_states_sizes((PosefieldStates *)db, NULL, &joints, NULL), POSEFIELD_STATUS_INVALID_HANDLE,
           "is a PosefieldDatabase, not a PosefieldStates");
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s DATABASE CHARACTER\n", argv[0]);
        return 2;
    }
    uint32_t version = 0;
    EXPECT_OK(posefield_abi_version(&version));
    EXPECT_TRUE(version == POSEFIELD_ABI_VERSION);
    PosefieldDatabase *db = NULL;
    EXPECT_OK(posefield_database_load(argv[1], &db));
    null_handles();
    wrong_lengths_and_nan(db);
    truncated_database(argv[1]);
    character_without_hands(db);
    use_after_free(db, argv[2]);
    EXPECT_OK(posefield_database_free(db));
    size_t live = 1;
    EXPECT_OK(posefield_live_handles(&live));
    EXPECT_TRUE(live == 0);
    printf("%s: %d failure(s)\n", argv[0], failures);
    return failures == 0 ? 0 : 1;
}
