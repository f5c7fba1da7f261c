/* The hostile Battery of the tests (fmu-src/master/tests/common/mod.rs, tests/python/hostile.py):
   its three placeholders in capitals ending in ACT are replaced by C statements before it is
   compiled, FILE_SCOPE by C definitions (a thread's function) or nothing. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fenv.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <xmmintrin.h>
struct callbacks {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*alloc)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, int);
    void *env;
};
typedef int (*step_t)(void *, double, double, int);
typedef int (*term_t)(void *);
static term_t real_term;
typedef void *(*inst_t)(const char *, int, const char *, const char *, const struct callbacks *, int, int);
static step_t real_step;
static inst_t real_inst;
static const struct callbacks *cb;
FILE_SCOPE
/* a library initializer that ends the process when the test asks (dlopen runs it) */
__attribute__((constructor)) static void ctor(void) {
    const char *e = getenv("HEV_TEST_CTOR_EXIT");
    if (e) exit(atoi(e));
    const char *f = getenv("HEV_TEST_CTOR_UNDERSCORE_EXIT");
    if (f) _exit(atoi(f)); /* no atexit handler runs: no chance to speak */
}
static void *real(const char *name) {
    Dl_info i;
    char p[4096];
    dladdr((void *)real, &i);
    snprintf(p, sizeof p - 32, "%s", i.dli_fname);
    strcpy(strrchr(p, '/') + 1, "Battery_real.so");
    return dlsym(dlopen(p, RTLD_NOW | RTLD_LOCAL), name);
}
void *fmi2Instantiate(const char *n, int k, const char *g, const char *r, const struct callbacks *f, int v, int l) {
    if (!real_inst) real_inst = (inst_t)real("fmi2Instantiate");
    cb = f;
    INSTANTIATE_ACT;
    return real_inst(n, k, g, r, f, v, l);
}
int fmi2Terminate(void *c) {
    if (!real_term) real_term = (term_t)real("fmi2Terminate");
    TERMINATE_ACT;
    return real_term(c);
}
int fmi2DoStep(void *c, double t, double h, int no_set) {
    if (!real_step) real_step = (step_t)real("fmi2DoStep");
    ACT;
    return real_step(c, t, h, no_set);
}
