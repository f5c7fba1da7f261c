/* Probe: a small FMI 2.0 Co-Simulation FMU written for cosim's tests (the standard's C API
 * declared here, no header from elsewhere). It has a variable of every type and can end the
 * simulation early:
 *   y      = gain * x + time                        (Real output; x Real input)
 *   i_out  = count + i_in                            (Integer output)
 *   b_out  = flag != b_in                            (Boolean output)
 *   e_out  = mode                                    (Enumeration output, 1..3; with label
 *            "bad-enum" 99, none of its type's items: a hostile FMU's answer)
 *   s_out  = label + ":" + s_in                      (String output; with label "NULL" a NULL
 *            pointer, with label "bad-utf8" bytes that are not UTF-8: a hostile FMU's answers)
 *   steps  = completed steps                         (Integer output)
 *   ix, ix_d = the integrals of x and x_d as held over each step (Real outputs; x_d a discrete
 *            Real input)
 * fmi2DoStep answers fmi2Discard (fmi2Terminated true) when the step would end after stop_at (a
 * Real parameter, default 1e300: never); fmi2LastSuccessfulTime is the step's start, or, with the
 * Boolean parameter partial, stop_at itself: the FMU computed up to its end inside the step (as the
 * Modelica Reference-FMUs' Stair does at its last event), its outputs valid there.
 * Compiled with -DPROBE_FORGETS_EARLY_VALUES, fmi2SetupExperiment resets every value to its start
 * value, as a real FMU does (20-sim's, in libcosim's demo.ssp): a value set before it is lost. The
 * standard allows setting values then (FMI 2.0, 4.2.4: from instantiated on); fmpy and libcosim
 * set them after fmi2SetupExperiment, and so must a master that loses nothing with such FMUs.
 * Compiled with -DPROBE_COUNTS_GETS, the output steps counts the fmi2GetReal calls made on the
 * instance instead of its steps (a master's calls per step counted where they arrive); with
 * -DPROBE_COUNTS_SETS, 100 for each fmi2SetReal call, 10 for each fmi2SetInteger and 1 for each
 * fmi2SetBoolean. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef int fmi2Status; /* OK 0, Warning 1, Discard 2, Error 3, Fatal 4 */
typedef int fmi2StatusKind;
typedef int fmi2Type;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define API __attribute__((visibility("default")))
#define GUID "{6b1e0f3c-6d0a-4c39-9a57-probe0000001}"

enum { VR_X = 0, VR_Y = 1, VR_GAIN = 2, VR_STOP_AT = 3, VR_TIME = 4, VR_X_D = 5, VR_IX = 6, VR_IX_D = 7 }; /* Real */
enum { VR_COUNT = 10, VR_I_IN = 11, VR_I_OUT = 12, VR_MODE = 13, VR_E_OUT = 14, VR_STEPS = 15 }; /* Integer, Enumeration */
enum { VR_FLAG = 20, VR_B_IN = 21, VR_B_OUT = 22, VR_PARTIAL = 23 };                /* Boolean */
enum { VR_LABEL = 30, VR_S_IN = 31, VR_S_OUT = 32 };                                /* String */

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    double x, gain, stop_at, time, x_d, ix, ix_d;
    int count, i_in, mode, steps, gets, sets;
    int flag, b_in, partial;
    char label[256], s_in[256], s_out[520];
    int terminated;
} Probe;

static void update(Probe *p) {
    snprintf(p->s_out, sizeof p->s_out, "%s:%s", p->label, p->s_in);
}

static fmi2Status fail(Probe *p, const char *msg) {
    if (p->cb.logger) p->cb.logger(p->cb.componentEnvironment, p->name, 3, "logStatusError", "%s", msg);
    return 3;
}

API const char *fmi2GetTypesPlatform(void) { return "default"; }
API const char *fmi2GetVersion(void) { return "2.0"; }
API fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) { (void)c; (void)on; (void)n; (void)cats; return 0; }

API fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res, const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)res; (void)vis; (void)log;
    if (type != 1 || !guid || strcmp(guid, GUID) != 0) return NULL;
    Probe *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    if (cb) p->cb = *cb;
    snprintf(p->name, sizeof p->name, "%s", name ? name : "");
    p->gain = 1.0; p->stop_at = 1e300; p->count = 1; p->mode = 1;
    strcpy(p->label, "probe");
    update(p);
    return p;
}
API void fmi2FreeInstance(fmi2Component c) { free(c); }
API fmi2Status fmi2Reset(fmi2Component c);
API fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real start, fmi2Boolean stop_on, fmi2Real stop) {
    (void)tol_on; (void)tol; (void)stop_on; (void)stop;
#ifdef PROBE_FORGETS_EARLY_VALUES
    fmi2Reset(c);
#endif
    ((Probe *)c)->time = start;
    return 0;
}
API fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return 0; }
API fmi2Status fmi2ExitInitializationMode(fmi2Component c) { update(c); return 0; }
API fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return 0; }
API fmi2Status fmi2Reset(fmi2Component c) {
    Probe *p = c;
    fmi2CallbackFunctions cb = p->cb;
    char name[128];
    memcpy(name, p->name, sizeof name);
    memset(p, 0, sizeof *p);
    p->cb = cb;
    memcpy(p->name, name, sizeof name);
    p->gain = 1.0; p->stop_at = 1e300; p->count = 1; p->mode = 1;
    strcpy(p->label, "probe");
    update(p);
    return 0;
}

API fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Probe *p = c;
    p->gets++;
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_X: v[i] = p->x; break;
        case VR_Y: v[i] = p->gain * p->x + p->time; break;
        case VR_GAIN: v[i] = p->gain; break;
        case VR_STOP_AT: v[i] = p->stop_at; break;
        case VR_TIME: v[i] = p->time; break;
        case VR_X_D: v[i] = p->x_d; break;
        case VR_IX: v[i] = p->ix; break;
        case VR_IX_D: v[i] = p->ix_d; break;
        default: return fail(p, "fmi2GetReal: unknown value reference");
    }
    return 0;
}
API fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Probe *p = c;
    p->sets += 100;
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_X: p->x = v[i]; break;
        case VR_X_D: p->x_d = v[i]; break;
        case VR_GAIN: p->gain = v[i]; break;
        case VR_STOP_AT: p->stop_at = v[i]; break;
        default: return fail(p, "fmi2SetReal: not settable");
    }
    return 0;
}
API fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Probe *p = c;
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_COUNT: v[i] = p->count; break;
        case VR_I_IN: v[i] = p->i_in; break;
        case VR_I_OUT: v[i] = p->count + p->i_in; break;
        case VR_MODE: v[i] = p->mode; break;
        case VR_E_OUT: v[i] = !strcmp(p->label, "bad-enum") ? 99 : p->mode; break;
#if defined(PROBE_COUNTS_GETS)
        case VR_STEPS: v[i] = p->gets; break;
#elif defined(PROBE_COUNTS_SETS)
        case VR_STEPS: v[i] = p->sets; break;
#else
        case VR_STEPS: v[i] = p->steps; break;
#endif
        default: return fail(p, "fmi2GetInteger: unknown value reference");
    }
    return 0;
}
API fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Probe *p = c;
    p->sets += 10;
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_COUNT: p->count = v[i]; break;
        case VR_I_IN: p->i_in = v[i]; break;
        case VR_MODE:
            if (v[i] < 1 || v[i] > 3) return fail(p, "mode outside 1..3");
            p->mode = v[i];
            break;
        default: return fail(p, "fmi2SetInteger: not settable");
    }
    return 0;
}
API fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Probe *p = c;
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_FLAG: v[i] = p->flag; break;
        case VR_B_IN: v[i] = p->b_in; break;
        case VR_B_OUT: v[i] = (p->flag != 0) != (p->b_in != 0); break;
        case VR_PARTIAL: v[i] = p->partial; break;
        default: return fail(p, "fmi2GetBoolean: unknown value reference");
    }
    return 0;
}
API fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Probe *p = c;
    p->sets += 1;
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_FLAG: p->flag = v[i] != 0; break;
        case VR_B_IN: p->b_in = v[i] != 0; break;
        case VR_PARTIAL: p->partial = v[i] != 0; break;
        default: return fail(p, "fmi2SetBoolean: not settable");
    }
    return 0;
}
API fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Probe *p = c;
    update(p);
    for (size_t i = 0; i < n; i++) switch (vr[i]) {
        case VR_LABEL: v[i] = p->label; break;
        case VR_S_IN: v[i] = p->s_in; break;
        /* a hostile FMU's answers, on demand: no string, or bytes that are not UTF-8 */
        case VR_S_OUT: v[i] = !strcmp(p->label, "NULL") ? NULL : !strcmp(p->label, "bad-utf8") ? "\xff\xfe" : p->s_out; break;
        default: return fail(p, "fmi2GetString: unknown value reference");
    }
    return 0;
}
API fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Probe *p = c;
    for (size_t i = 0; i < n; i++) {
        if (!v[i]) return fail(p, "fmi2SetString: NULL");
        switch (vr[i]) {
            case VR_LABEL: snprintf(p->label, sizeof p->label, "%s", v[i]); break;
            case VR_S_IN: snprintf(p->s_in, sizeof p->s_in, "%s", v[i]); break;
            default: return fail(p, "fmi2SetString: not settable");
        }
    }
    update(p);
    return 0;
}

API fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Probe *p = c;
    (void)no_prior;
    if (t + h > p->stop_at + 1e-9) {
        p->terminated = 1;
        if (p->partial && p->stop_at > t) p->time = p->stop_at; /* computed up to stop_at */
        return 2; /* fmi2Discard: this FMU ends the simulation here */
    }
    p->time = t + h;
    p->steps++;
    p->ix += p->x * h; /* the inputs as held over the step */
    p->ix_d += p->x_d * h;
    return 0;
}
API fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return 3; }
API fmi2Status fmi2GetStatus(fmi2Component c, fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return 2; }
API fmi2Status fmi2GetRealStatus(fmi2Component c, fmi2StatusKind k, fmi2Real *v) {
    if (k != 2) return 2;
    *v = ((Probe *)c)->time;
    return 0;
}
API fmi2Status fmi2GetIntegerStatus(fmi2Component c, fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return 2; }
API fmi2Status fmi2GetBooleanStatus(fmi2Component c, fmi2StatusKind k, fmi2Boolean *v) {
    if (k != 3) return 2;
    *v = ((Probe *)c)->terminated;
    return 0;
}
API fmi2Status fmi2GetStringStatus(fmi2Component c, fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return 2; }

/* Not supported (the model description says so): each returns fmi2Error. */
API fmi2Status fmi2GetFMUstate(fmi2Component c, void **s) { (void)s; return fail(c, "no FMU state"); }
API fmi2Status fmi2SetFMUstate(fmi2Component c, void *s) { (void)s; return fail(c, "no FMU state"); }
API fmi2Status fmi2FreeFMUstate(fmi2Component c, void **s) { (void)s; return fail(c, "no FMU state"); }
API fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, void *s, size_t *n) { (void)s; (void)n; return fail(c, "no FMU state"); }
API fmi2Status fmi2SerializeFMUstate(fmi2Component c, void *s, char b[], size_t n) { (void)s; (void)b; (void)n; return fail(c, "no FMU state"); }
API fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const char b[], size_t n, void **s) { (void)b; (void)n; (void)s; return fail(c, "no FMU state"); }
API fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real df[]) {
    (void)a; (void)na; (void)b; (void)nb; (void)dv; (void)df; return fail(c, "no directional derivatives");
}
API fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; return fail(c, "cannot interpolate inputs");
}
API fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; return fail(c, "no output derivatives");
}
