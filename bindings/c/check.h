/* A few lines of test harness for the C tests: each check prints what failed and counts it. */
#ifndef POSEFIELD_CHECK_H
#define POSEFIELD_CHECK_H

#include <stdio.h>
#include <string.h>

#include "posefield.h"

static int failures = 0;

/* The calling thread's last error message (into a static buffer: one thread's use at a time). */
static const char *last_error(void) {
    static char message[2048];
    size_t needed = 0;
    if (posefield_last_error_message(message, sizeof message, &needed) != POSEFIELD_STATUS_OK) {
        snprintf(message, sizeof message, "(message of %zu bytes did not fit)", needed);
    }
    return message;
}

/* `call` returns `expected` and its message says `says` ("" for a call that succeeds). */
#define EXPECT(call, expected, says)                                                          \
    do {                                                                                      \
        PosefieldStatus got_ = (call);                                                        \
        const char *message_ = last_error();                                                  \
        if (got_ != (expected) || strstr(message_, (says)) == NULL) {                         \
            fprintf(stderr, "%s:%d: %s\n  gave %s (%s), expected %s saying '%s'\n", __FILE__,  \
                    __LINE__, #call, posefield_status_name(got_), message_,                    \
                    posefield_status_name(expected), (says));                                  \
            failures++;                                                                       \
        }                                                                                     \
    } while (0)

#define EXPECT_OK(call) EXPECT(call, POSEFIELD_STATUS_OK, "")

#define EXPECT_TRUE(cond)                                                                     \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            fprintf(stderr, "%s:%d: %s is false\n", __FILE__, __LINE__, #cond);               \
            failures++;                                                                       \
        }                                                                                     \
    } while (0)

#endif
