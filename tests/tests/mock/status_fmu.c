/* A mock FMI 2.0 CS binary for the importer's status handling: fmi2DoStep returns the status
 * named by the instance name ("warning", "discard", "error", "fatal"; anything else: fmi2OK) and
 * logs a printf-style message with arguments (to exercise the logger shim's formatting).
 * Counters of DoStep / Terminate / FreeInstance calls are exported for the test to read. */
#include <stdlib.h>
#include <string.h>

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*free_memory)(void *);
    void *step_finished;
    void *environment;
} callbacks;

typedef struct {
    int status;
    const callbacks *cb;
} instance;

int mock_step_count = 0;
int mock_terminate_count = 0;
int mock_free_count = 0;

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }

void *fmi2Instantiate(const char *name, int type, const char *guid, const char *resources,
                      const callbacks *cb, int visible, int logging_on) {
    static const char *names[] = {"ok", "warning", "discard", "error", "fatal"};
    instance *self = calloc(1, sizeof *self);
    for (int s = 0; s < 5; s++) {
        if (strcmp(name, names[s]) == 0) self->status = s;
    }
    self->cb = cb;
    return self;
}

void fmi2FreeInstance(void *c) {
    mock_free_count++;
    free(c);
}

int fmi2DoStep(void *c, double t, double h, int no_prior) {
    instance *self = c;
    mock_step_count++;
    if (self->status != 0) {
        self->cb->logger(self->cb->environment, "mock", self->status, "logStatus",
                         "step %d at t = %g s: %s", mock_step_count, t, "mock status");
    }
    return self->status;
}

int fmi2Terminate(void *c) {
    mock_terminate_count++;
    return 0;
}

#define RETURNS_OK(name, ...) \
    int name(__VA_ARGS__) { return 0; }
RETURNS_OK(fmi2SetDebugLogging, void *c, int on, size_t n, const char *const *cats)
RETURNS_OK(fmi2SetupExperiment, void *c, int td, double tol, double t0, int sd, double t1)
RETURNS_OK(fmi2EnterInitializationMode, void *c)
RETURNS_OK(fmi2ExitInitializationMode, void *c)
RETURNS_OK(fmi2Reset, void *c)
RETURNS_OK(fmi2GetReal, void *c, const unsigned *vr, size_t n, double *v)
RETURNS_OK(fmi2GetInteger, void *c, const unsigned *vr, size_t n, int *v)
RETURNS_OK(fmi2GetBoolean, void *c, const unsigned *vr, size_t n, int *v)
RETURNS_OK(fmi2GetString, void *c, const unsigned *vr, size_t n, const char **v)
RETURNS_OK(fmi2SetReal, void *c, const unsigned *vr, size_t n, const double *v)
RETURNS_OK(fmi2SetInteger, void *c, const unsigned *vr, size_t n, const int *v)
RETURNS_OK(fmi2SetBoolean, void *c, const unsigned *vr, size_t n, const int *v)
RETURNS_OK(fmi2SetString, void *c, const unsigned *vr, size_t n, const char *const *v)
RETURNS_OK(fmi2GetFMUstate, void *c, void **s)
RETURNS_OK(fmi2SetFMUstate, void *c, void *s)
RETURNS_OK(fmi2FreeFMUstate, void *c, void **s)
RETURNS_OK(fmi2SerializedFMUstateSize, void *c, void *s, size_t *n)
RETURNS_OK(fmi2SerializeFMUstate, void *c, void *s, char *b, size_t n)
RETURNS_OK(fmi2DeSerializeFMUstate, void *c, const char *b, size_t n, void **s)
RETURNS_OK(fmi2GetDirectionalDerivative, void *c, const unsigned *u, size_t nu, const unsigned *k,
           size_t nk, const double *dk, double *du)
RETURNS_OK(fmi2SetRealInputDerivatives, void *c, const unsigned *vr, size_t n, const int *o,
           const double *v)
RETURNS_OK(fmi2GetRealOutputDerivatives, void *c, const unsigned *vr, size_t n, const int *o,
           double *v)
RETURNS_OK(fmi2CancelStep, void *c)
RETURNS_OK(fmi2GetStatus, void *c, int k, int *v)
RETURNS_OK(fmi2GetRealStatus, void *c, int k, double *v)
RETURNS_OK(fmi2GetIntegerStatus, void *c, int k, int *v)
RETURNS_OK(fmi2GetBooleanStatus, void *c, int k, int *v)
RETURNS_OK(fmi2GetStringStatus, void *c, int k, const char **v)
