/* One rig shared by character states on several threads stepping at once (each thread's state
 * handle its own, the rig read by all without a lock): every state's frames are exactly those it
 * steps alone.
 *
 *   test_threads DATABASE */

#define _POSIX_C_SOURCE 200112L /* pthread barriers */
#include <pthread.h>
#include <stdlib.h>

#include "check.h"

#define THREADS 4
#define FRAMES 40

struct job {
    PosefieldRig *rig;
    pthread_barrier_t *start; /* null: run alone */
    int index;
    size_t joints;
    double *frames; /* FRAMES x 4 x joints rotations */
    int failures;
};

static void *run(void *arg) {
    struct job *job = arg;
    PosefieldStates *state = NULL;
    if (posefield_states_new(job->rig, "apf", NULL, 1, 0, &state) != POSEFIELD_STATUS_OK) {
        job->failures++;
        return NULL;
    }
    double hand[3];
    int bad = posefield_states_sizes(state, NULL, &job->joints, NULL) != POSEFIELD_STATUS_OK ||
              posefield_states_effector_positions(state, 0, hand, 3) != POSEFIELD_STATUS_OK;
    job->frames = malloc(FRAMES * 4 * job->joints * sizeof(double));
    if (job->start) pthread_barrier_wait(job->start);
    for (int f = 0; f < FRAMES && !bad; f++) {
        /* A path of the job's own: each thread's state does different work. */
        double target[3] = {hand[0] + 0.3 * f, hand[1] + 0.2 * f * (job->index + 1), hand[2] + job->index};
        double *out = &job->frames[(size_t)f * 4 * job->joints];
        bad = posefield_states_step(state, target, 3, NULL, 0, 1.0, NULL, 0, POSEFIELD_ROOT_KEEP, NULL, 0) !=
                  POSEFIELD_STATUS_OK ||
              posefield_states_rotations(state, 0, out, 4 * job->joints) != POSEFIELD_STATUS_OK;
    }
    job->failures += bad;
    posefield_states_free(state);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s DATABASE\n", argv[0]);
        return 2;
    }
    PosefieldDatabase *db = NULL;
    PosefieldRig *rig = NULL;
    EXPECT_OK(posefield_database_load(argv[1], &db));
    EXPECT_OK(posefield_rig_new(db, NULL, NULL, &rig));
    struct job alone[THREADS], together[THREADS];
    pthread_t threads[THREADS];
    pthread_barrier_t start;
    pthread_barrier_init(&start, NULL, THREADS);
    for (int k = 0; k < THREADS; k++) {
        alone[k] = (struct job){rig, NULL, k, 0, NULL, 0};
        run(&alone[k]);
        together[k] = (struct job){rig, &start, k, 0, NULL, 0};
    }
    for (int k = 0; k < THREADS; k++) pthread_create(&threads[k], NULL, run, &together[k]);
    for (int k = 0; k < THREADS; k++) pthread_join(threads[k], NULL);
    pthread_barrier_destroy(&start);
    for (int k = 0; k < THREADS; k++) {
        EXPECT_TRUE(alone[k].failures == 0 && together[k].failures == 0);
        size_t bytes = FRAMES * 4 * alone[k].joints * sizeof(double);
        EXPECT_TRUE(alone[k].frames && together[k].frames && memcmp(alone[k].frames, together[k].frames, bytes) == 0);
        free(alone[k].frames);
        free(together[k].frames);
    }
    EXPECT_OK(posefield_rig_free(rig));
    EXPECT_OK(posefield_database_free(db));
    printf("%s: %d threads x %d frames, %d failure(s)\n", argv[0], THREADS, FRAMES, failures);
    return failures == 0 ? 0 : 1;
}
