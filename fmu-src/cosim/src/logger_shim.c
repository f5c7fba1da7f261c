/* fmi2CallbackLogger for the Rust master: formats the printf-style message with its variadic
 * arguments, then hands the finished text to the Rust sink stored in componentEnvironment. */
#include <stdarg.h>
#include <stdio.h>

typedef void (*hev_sink_fn)(void *user, const char *instance, int status, const char *category,
                            const char *message);

struct hev_log_env {
    hev_sink_fn sink;
    void *user;
};

void fmi_glue_logger(void *env, const char *instance, int status, const char *category,
                     const char *message, ...) {
    char buf[8192];
    struct hev_log_env *e = (struct hev_log_env *)env;
    va_list args;
    if (!e || !e->sink) return;
    va_start(args, message);
    vsnprintf(buf, sizeof buf, message ? message : "", args);
    va_end(args);
    e->sink(e->user, instance ? instance : "", status, category ? category : "", buf);
}
