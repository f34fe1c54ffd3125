/* The FMI 2.0 logger callback is C-variadic (printf-style), which stable Rust cannot define.
 * This shim is the callback the importer hands to fmi2Instantiate: it formats the message with
 * vsnprintf and passes the finished string to a plain (non-variadic) Rust function.
 *
 * The FMU calls the logger with its componentEnvironment pointer; the importer makes that point
 * to a `stage_log_sink`, whose first field is the Rust function and second its context. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*stage_log_fn)(void *context, const char *instance_name, int status,
                             const char *category, const char *message);

typedef struct {
    stage_log_fn log;
    void *context;
} stage_log_sink;

void stage_fmi2_logger(void *component_environment, const char *instance_name, int status,
                       const char *category, const char *message, ...) {
    stage_log_sink *sink = (stage_log_sink *)component_environment;
    if (sink == NULL || sink->log == NULL) {
        return;
    }
    if (message == NULL) {
        sink->log(sink->context, instance_name, status, category, "(null message)");
        return;
    }
    char small[512];
    va_list args;
    va_start(args, message);
    va_list again;
    va_copy(again, args);
    int needed = vsnprintf(small, sizeof small, message, args);
    va_end(args);
    if (needed < 0) {
        sink->log(sink->context, instance_name, status, category, message);
    } else if ((size_t)needed < sizeof small) {
        sink->log(sink->context, instance_name, status, category, small);
    } else {
        char *large = (char *)malloc((size_t)needed + 1);
        if (large == NULL) {
            sink->log(sink->context, instance_name, status, category, small);
        } else {
            vsnprintf(large, (size_t)needed + 1, message, again);
            sink->log(sink->context, instance_name, status, category, large);
            free(large);
        }
    }
    va_end(again);
}

/* fmi2CallbackAllocateMemory / fmi2CallbackFreeMemory: calloc and free, as the standard asks. */
void *stage_fmi2_allocate(size_t n_objects, size_t size) { return calloc(n_objects, size); }

void stage_fmi2_free(void *object) { free(object); }
