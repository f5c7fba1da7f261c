/*
 * The ABI check: compiled against the standard's fmi2Functions.h (the copy fmpy ships), this
 * program loads an extracted FMU's shared library with dlopen, resolves every function the
 * header declares (Model Exchange ones too: importers that load them all refuse a library that
 * lacks one) through the standard's function *types*, and runs one instance through its whole
 * life cycle. A signature that differs from the standard's is then caught by the C compiler's
 * types and by the run, not only by ctypes. The Model Exchange functions, called on this
 * Co-Simulation instance, must answer fmi2Error with a message from the instance.
 *
 * The list of functions, fmi2_functions.inc (one FMI_FUNCTION(name) per function), is generated
 * from the header by tests/python/fmi_header.py; tests/c/check.sh builds and runs this program.
 *
 * usage: fmi2_lifecycle <extracted FMU folder> <modelIdentifier> <guid>
 * With modelIdentifier "Battery", the SOC is also checked against eq. 2.17.
 */
#include <dlfcn.h>
#include <math.h>
#include <stddef.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static int failures = 0, checks = 0;
static int errors_logged = 0;
/* The last fmi2Error message and the instance name it came with. */
static char last_error[4096], last_error_instance[256];

#define CHECK(cond, ...)                                                  \
    do {                                                                  \
        checks++;                                                         \
        if (!(cond)) {                                                    \
            failures++;                                                   \
            fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);          \
            fprintf(stderr, __VA_ARGS__);                                 \
            fprintf(stderr, "\n");                                        \
        }                                                                 \
    } while (0)

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char buf[4096];
    va_list args;
    (void)env;
    va_start(args, message);
    vsnprintf(buf, sizeof buf, message, args);
    va_end(args);
    if (status == fmi2Error) {
        errors_logged++;
        snprintf(last_error, sizeof last_error, "%s", buf);
        snprintf(last_error_instance, sizeof last_error_instance, "%s", name ? name : "(NULL)");
    }
    printf("  [%s] %s (status %d): %s\n", name, category, (int)status, buf);
}

/* One field per function of the header, of the header's own type fmi2<Name>TYPE. (The name
 * f is a macro of the header, fmi2FullName(f), that gives f itself; # and ## take it as written.) */
struct fmi2_api {
#define FMI_FUNCTION(f) f##TYPE *f;
#include "fmi2_functions.inc"
#undef FMI_FUNCTION
};

static const struct {
    const char *name;
    size_t offset;
} api_table[] = {
#define FMI_FUNCTION(f) {#f, offsetof(struct fmi2_api, f)},
#include "fmi2_functions.inc"
#undef FMI_FUNCTION
};

/* dlsym returns a data pointer; POSIX guarantees a function's address fits in it. */
typedef char function_pointer_fits_void_pointer[sizeof(void (*)(void)) == sizeof(void *) ? 1 : -1];

/* Resolves every function of the header; the number found, or -1 if one is missing. */
static int resolve_all(void *lib, struct fmi2_api *api) {
    int n = (int)(sizeof api_table / sizeof api_table[0]), missing = 0;
    for (int i = 0; i < n; i++) {
        void *sym = dlsym(lib, api_table[i].name);
        CHECK(sym != NULL, "symbol %s of fmi2Functions.h is not exported", api_table[i].name);
        if (!sym) missing++;
        memcpy((char *)api + api_table[i].offset, &sym, sizeof sym);
    }
    return missing ? -1 : n;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s <extracted FMU folder> <modelIdentifier> <guid>\n", argv[0]);
        return 2;
    }
    const char *id = argv[2], *guid = argv[3];
    char dir[4096], path[4200], uri[4300];
    if (!realpath(argv[1], dir)) {
        fprintf(stderr, "no such folder: %s\n", argv[1]);
        return 2;
    }
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);

    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        return 1;
    }

    struct fmi2_api api;
    int resolved = resolve_all(lib, &api);
    if (resolved < 0) {
        dlclose(lib);
        return 1;
    }
    printf("resolved the %d functions of fmi2Functions.h\n", resolved);
    fmi2GetTypesPlatformTYPE *getTypesPlatform = api.fmi2GetTypesPlatform;
    fmi2GetVersionTYPE *getVersion = api.fmi2GetVersion;
    fmi2SetDebugLoggingTYPE *setDebugLogging = api.fmi2SetDebugLogging;
    fmi2InstantiateTYPE *instantiate = api.fmi2Instantiate;
    fmi2FreeInstanceTYPE *freeInstance = api.fmi2FreeInstance;
    fmi2SetupExperimentTYPE *setupExperiment = api.fmi2SetupExperiment;
    fmi2EnterInitializationModeTYPE *enterInit = api.fmi2EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInit = api.fmi2ExitInitializationMode;
    fmi2TerminateTYPE *terminate = api.fmi2Terminate;
    fmi2ResetTYPE *reset = api.fmi2Reset;
    fmi2GetRealTYPE *getReal = api.fmi2GetReal;
    fmi2GetIntegerTYPE *getInteger = api.fmi2GetInteger;
    fmi2GetBooleanTYPE *getBoolean = api.fmi2GetBoolean;
    fmi2GetStringTYPE *getString = api.fmi2GetString;
    fmi2SetRealTYPE *setReal = api.fmi2SetReal;
    fmi2SetIntegerTYPE *setInteger = api.fmi2SetInteger;
    fmi2SetBooleanTYPE *setBoolean = api.fmi2SetBoolean;
    fmi2SetStringTYPE *setString = api.fmi2SetString;
    fmi2GetFMUstateTYPE *getFMUstate = api.fmi2GetFMUstate;
    fmi2SetFMUstateTYPE *setFMUstate = api.fmi2SetFMUstate;
    fmi2FreeFMUstateTYPE *freeFMUstate = api.fmi2FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *serializedSize = api.fmi2SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *serialize = api.fmi2SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *deserialize = api.fmi2DeSerializeFMUstate;
    fmi2GetDirectionalDerivativeTYPE *getDirDer = api.fmi2GetDirectionalDerivative;
    fmi2SetRealInputDerivativesTYPE *setInDer = api.fmi2SetRealInputDerivatives;
    fmi2GetRealOutputDerivativesTYPE *getOutDer = api.fmi2GetRealOutputDerivatives;
    fmi2DoStepTYPE *doStep = api.fmi2DoStep;
    fmi2CancelStepTYPE *cancelStep = api.fmi2CancelStep;
    fmi2GetStatusTYPE *getStatus = api.fmi2GetStatus;
    fmi2GetRealStatusTYPE *getRealStatus = api.fmi2GetRealStatus;
    fmi2GetIntegerStatusTYPE *getIntegerStatus = api.fmi2GetIntegerStatus;
    fmi2GetBooleanStatusTYPE *getBooleanStatus = api.fmi2GetBooleanStatus;
    fmi2GetStringStatusTYPE *getStringStatus = api.fmi2GetStringStatus;

    CHECK(strcmp(getTypesPlatform(), fmi2TypesPlatform) == 0, "types platform %s", getTypesPlatform());
    CHECK(strcmp(getVersion(), fmi2Version) == 0, "version %s", getVersion());

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};

    /* A wrong GUID gives NULL and a logged error. */
    int before = errors_logged;
    fmi2Component bad = instantiate("bad", fmi2CoSimulation, "{not-the-guid}", uri, &cb, fmi2False, fmi2False);
    CHECK(bad == NULL && errors_logged == before + 1, "wrong GUID must fail with a message");

    fmi2Component c = instantiate("c_abi", fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2False);
    CHECK(c != NULL, "instantiate");
    if (!c) return 1;
    const fmi2String cats[] = {"logEvents"};
    CHECK(setDebugLogging(c, fmi2True, 1, cats) == fmi2OK, "setDebugLogging");

    /* An illegal call: a step before initialization. Then reset brings it back. */
    before = errors_logged;
    CHECK(doStep(c, 0.0, 1.0, fmi2True) == fmi2Error && errors_logged == before + 1, "doStep before init");
    CHECK(reset(c) == fmi2OK, "reset after error");

    CHECK(setupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 100.0) == fmi2OK, "setupExperiment");
    CHECK(enterInit(c) == fmi2OK, "enterInitializationMode");
    CHECK(exitInit(c) == fmi2OK, "exitInitializationMode");

    int battery = strcmp(id, "Battery") == 0;
    const fmi2ValueReference vr_i = 20, vr_soc = 30, vr_limit = 38, vr_n = 2, vr_table = 10;
    const double current = 20.0, h = 0.5;
    if (battery) CHECK(setReal(c, &vr_i, 1, &current) == fmi2OK, "setReal i_batt");

    double t = 0.0;
    for (int k = 0; k < 100; k++, t += h) CHECK(doStep(c, t, h, fmi2True) == fmi2OK, "doStep at %g", t);

    fmi2FMUstate state = NULL;
    CHECK(getFMUstate(c, &state) == fmi2OK && state != NULL, "getFMUstate");
    size_t size = 0;
    CHECK(serializedSize(c, state, &size) == fmi2OK && size > 0, "serializedFMUstateSize");
    fmi2Byte *bytes = malloc(size);
    CHECK(serialize(c, state, bytes, size) == fmi2OK, "serializeFMUstate");

    double soc_at_50 = 0.0, soc_end = 0.0, soc_again = 0.0;
    if (battery) {
        getReal(c, &vr_soc, 1, &soc_at_50);
        double expected = 0.6 - current * 50.0 / (3600.0 * 6.2);
        CHECK(fabs(soc_at_50 - expected) < 1e-12, "SOC %.15g, eq. 2.17 gives %.15g", soc_at_50, expected);
        fmi2Integer n = 0;
        CHECK(getInteger(c, &vr_n, 1, &n) == fmi2OK && n == 38, "n_modules");
        fmi2Boolean limit = 1;
        CHECK(getBoolean(c, &vr_limit, 1, &limit) == fmi2OK && limit == fmi2False, "limit_active");
        fmi2String table = NULL;
        CHECK(getString(c, &vr_table, 1, &table) == fmi2OK && table && strstr(table, ".csv"), "ocv_table");
    }
    for (int k = 0; k < 20; k++, t += h) doStep(c, t, h, fmi2True);
    if (battery) getReal(c, &vr_soc, 1, &soc_end);

    /* Back to t = 50 through the de-serialized state, and the same 20 steps again. */
    fmi2FMUstate restored = NULL;
    CHECK(deserialize(c, bytes, size, &restored) == fmi2OK && restored != NULL, "deSerializeFMUstate");
    CHECK(setFMUstate(c, restored) == fmi2OK, "setFMUstate");
    fmi2Real last = -1;
    CHECK(getRealStatus(c, fmi2LastSuccessfulTime, &last) == fmi2OK && last == 50.0, "lastSuccessfulTime %g", last);
    t = 50.0;
    for (int k = 0; k < 20; k++, t += h) doStep(c, t, h, fmi2True);
    if (battery) {
        getReal(c, &vr_soc, 1, &soc_again);
        CHECK(soc_again == soc_end, "restored run %.17g differs from %.17g", soc_again, soc_end);
    }
    /* A corrupted byte vector is refused. */
    bytes[size / 2] ^= 0x5a;
    fmi2FMUstate junk = NULL;
    CHECK(deserialize(c, bytes, size, &junk) == fmi2Error && junk == NULL, "corrupted state accepted");
    free(bytes);
    CHECK(reset(c) == fmi2OK, "reset after corrupted state");
    CHECK(freeFMUstate(c, &state) == fmi2OK && state == NULL, "freeFMUstate");
    CHECK(freeFMUstate(c, &restored) == fmi2OK, "freeFMUstate 2");

    /* Statuses of a synchronous slave; unsupported functions. */
    CHECK(setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup 2");
    CHECK(enterInit(c) == fmi2OK && exitInit(c) == fmi2OK, "init 2");
    CHECK(doStep(c, 0.0, 1.0, fmi2True) == fmi2OK, "step 2");
    fmi2Status st;
    CHECK(getStatus(c, fmi2DoStepStatus, &st) == fmi2Discard, "getStatus(DoStepStatus) must be fmi2Discard");
    fmi2Boolean terminated = 1;
    CHECK(getBooleanStatus(c, fmi2Terminated, &terminated) == fmi2OK && !terminated, "terminated status");
    fmi2Integer ist;
    CHECK(getIntegerStatus(c, fmi2DoStepStatus, &ist) == fmi2Discard, "integer status");
    fmi2String sst;
    CHECK(getStringStatus(c, fmi2PendingStatus, &sst) == fmi2Discard, "string status");
    fmi2Real dv = 1, dz = 0;
    CHECK(getDirDer(c, &vr_soc, 1, &vr_i, 1, &dv, &dz) == fmi2Error, "directional derivative");
    CHECK(reset(c) == fmi2OK, "reset 3");
    fmi2Integer order = 1;
    CHECK(setInDer(c, &vr_i, 1, &order, &dv) == fmi2Error, "setRealInputDerivatives");
    CHECK(reset(c) == fmi2OK && setupExperiment(c, fmi2False, 0, 0, fmi2False, 0) == fmi2OK, "reset 4");
    CHECK(enterInit(c) == fmi2OK && exitInit(c) == fmi2OK, "init 4");
    CHECK(getOutDer(c, &vr_soc, 1, &order, &dz) == fmi2Error, "getRealOutputDerivatives");
    CHECK(cancelStep(c) == fmi2Error, "cancelStep");
    CHECK(reset(c) == fmi2OK, "reset 5");

    /* The Model Exchange functions on this Co-Simulation instance, each after a step: fmi2Error,
     * and one error message from this instance naming the function and saying why. An error
     * ends the instance's simulation (FMI 2.0.2, 2.1.3); fmi2Reset takes it back. With a NULL
     * instance, the same functions answer fmi2Error (and do not crash). */
    fmi2EventInfo event_info;
    memset(&event_info, 0, sizeof event_info);
    fmi2Boolean enter_event = fmi2False, terminate_sim = fmi2False;
    fmi2Real x[1] = {0.0};
    const size_t nx = 1;
#define EXPECT_CS_ONLY(fn, call_c, call_null)                                                              \
    do {                                                                                               \
        CHECK(setupExperiment(c, fmi2False, 0, 0, fmi2False, 0) == fmi2OK && enterInit(c) == fmi2OK && \
                  exitInit(c) == fmi2OK && doStep(c, 0.0, 1.0, fmi2True) == fmi2OK,                    \
              "a step before %s", fn);                                                                 \
        before = errors_logged;                                                                        \
        last_error[0] = last_error_instance[0] = '\0';                                                 \
        CHECK((call_c) == fmi2Error, "%s on a Co-Simulation instance must be fmi2Error", fn);           \
        CHECK(errors_logged == before + 1 && strcmp(last_error_instance, "c_abi") == 0 &&             \
                  strstr(last_error, fn) && strstr(last_error, id) &&                                  \
                  strstr(last_error, "Co-Simulation-only"),                                            \
              "%s: %d messages, the last from [%s]: '%s'", fn, errors_logged - before,                 \
              last_error_instance, last_error);                                                        \
        CHECK(doStep(c, 1.0, 1.0, fmi2True) == fmi2Error, "a step after %s's error", fn);              \
        CHECK(reset(c) == fmi2OK, "reset after %s", fn);                                               \
        CHECK((call_null) == fmi2Error, "%s with a NULL instance must be fmi2Error", fn);              \
    } while (0)
    EXPECT_CS_ONLY("fmi2EnterEventMode", api.fmi2EnterEventMode(c), api.fmi2EnterEventMode(NULL));
    EXPECT_CS_ONLY("fmi2NewDiscreteStates", api.fmi2NewDiscreteStates(c, &event_info),
                   api.fmi2NewDiscreteStates(NULL, &event_info));
    EXPECT_CS_ONLY("fmi2EnterContinuousTimeMode", api.fmi2EnterContinuousTimeMode(c),
                   api.fmi2EnterContinuousTimeMode(NULL));
    EXPECT_CS_ONLY("fmi2CompletedIntegratorStep",
                   api.fmi2CompletedIntegratorStep(c, fmi2True, &enter_event, &terminate_sim),
                   api.fmi2CompletedIntegratorStep(NULL, fmi2True, &enter_event, &terminate_sim));
    EXPECT_CS_ONLY("fmi2SetTime", api.fmi2SetTime(c, 1.0), api.fmi2SetTime(NULL, 1.0));
    EXPECT_CS_ONLY("fmi2SetContinuousStates", api.fmi2SetContinuousStates(c, x, nx),
                   api.fmi2SetContinuousStates(NULL, x, nx));
    EXPECT_CS_ONLY("fmi2GetDerivatives", api.fmi2GetDerivatives(c, x, nx), api.fmi2GetDerivatives(NULL, x, nx));
    EXPECT_CS_ONLY("fmi2GetEventIndicators", api.fmi2GetEventIndicators(c, x, nx),
                   api.fmi2GetEventIndicators(NULL, x, nx));
    EXPECT_CS_ONLY("fmi2GetContinuousStates", api.fmi2GetContinuousStates(c, x, nx),
                   api.fmi2GetContinuousStates(NULL, x, nx));
    EXPECT_CS_ONLY("fmi2GetNominalsOfContinuousStates", api.fmi2GetNominalsOfContinuousStates(c, x, nx),
                   api.fmi2GetNominalsOfContinuousStates(NULL, x, nx));
#undef EXPECT_CS_ONLY
    /* Nothing was written through the output arguments. */
    CHECK(x[0] == 0.0 && enter_event == fmi2False && terminate_sim == fmi2False &&
              event_info.newDiscreteStatesNeeded == fmi2False,
          "an unsupported function wrote to its arguments");

    /* NULL arguments are errors, not crashes. */
    CHECK(getReal(NULL, &vr_soc, 1, &dz) == fmi2Error, "NULL instance");
    CHECK(instantiate("x", fmi2CoSimulation, guid, uri, NULL, fmi2False, fmi2False) == NULL, "NULL callbacks");
    const fmi2Real one = 1.0;
    CHECK(setReal(c, NULL, 1, &one) == fmi2Error, "NULL vr array");
    CHECK(reset(c) == fmi2OK, "reset 6");
    fmi2Boolean b = 0;
    CHECK(setBoolean(c, NULL, 0, NULL) == fmi2OK && setInteger(c, NULL, 0, NULL) == fmi2OK &&
          setString(c, NULL, 0, NULL) == fmi2OK && getBoolean(c, NULL, 0, &b) == fmi2Error,
          "nvr == 0 is a no-op; getBoolean in Instantiated is illegal");
    CHECK(reset(c) == fmi2OK, "reset 7");

    CHECK(setupExperiment(c, fmi2False, 0, 0, fmi2False, 0) == fmi2OK, "setup 8");
    CHECK(enterInit(c) == fmi2OK && exitInit(c) == fmi2OK, "init 8");
    CHECK(terminate(c) == fmi2OK, "terminate");
    freeInstance(c);
    dlclose(lib);

    printf("%d passed, %d failed\n", checks - failures, failures);
    return failures ? 1 : 0;
}
