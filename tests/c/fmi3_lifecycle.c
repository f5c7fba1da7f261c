/*
 * The FMI 3.0 ABI check, beside fmi2_lifecycle.c: compiled against the standard's
 * fmi3Functions.h (the copy fmpy ships), this program loads an extracted FMI 3.0 FMU's shared
 * library with dlopen, resolves every function the header declares through the standard's
 * function types, and calls each of them: the Co-Simulation life cycle with fmi3DoStep's
 * output arguments, the typed getters and setters with nValues, the FMU state, and every
 * function these FMUs do not support, which must answer fmi3Error with one logged message that
 * names the instance and the function (the Model Exchange and Scheduled Execution
 * instantiate functions: NULL and a message).
 *
 * The list of functions, fmi3_functions.inc, is generated from the header by
 * tests/python/fmi_header.py; tests/c/check.sh builds and runs this program under valgrind.
 *
 * usage: fmi3_lifecycle <extracted FMU folder> <modelIdentifier> <instantiationToken> <vr of time>
 * With modelIdentifier "Battery", the SOC is also checked against eq. 2.17.
 */
#include <dlfcn.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static int failures = 0, checks = 0;
static int errors_logged = 0;
/* The last fmi3Error message (the glue starts it with "[instance name] "). */
static char last_error[4096];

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

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                        fmi3String message) {
    (void)env;
    if (status == fmi3Error) {
        errors_logged++;
        snprintf(last_error, sizeof last_error, "%s", message);
    }
    printf("  %s (status %d): %s\n", category, (int)status, message);
}

struct fmi3_api {
#define FMI_FUNCTION(f) f##TYPE *f;
#include "fmi3_functions.inc"
#undef FMI_FUNCTION
};

static const struct {
    const char *name;
    size_t offset;
} api_table[] = {
#define FMI_FUNCTION(f) {#f, offsetof(struct fmi3_api, f)},
#include "fmi3_functions.inc"
#undef FMI_FUNCTION
};

typedef char function_pointer_fits_void_pointer[sizeof(void (*)(void)) == sizeof(void *) ? 1 : -1];

static int resolve_all(void *lib, struct fmi3_api *api) {
    int n = (int)(sizeof api_table / sizeof api_table[0]), missing = 0;
    for (int i = 0; i < n; i++) {
        void *sym = dlsym(lib, api_table[i].name);
        CHECK(sym != NULL, "symbol %s of fmi3Functions.h is not exported", api_table[i].name);
        if (!sym) missing++;
        memcpy((char *)api + api_table[i].offset, &sym, sizeof sym);
    }
    return missing ? -1 : n;
}

/* One error message, from the instance [c_abi], naming the function `fn`. */
static int one_error_naming(int before, const char *fn) {
    return errors_logged == before + 1 && strncmp(last_error, "[c_abi] ", 8) == 0 && strstr(last_error, fn) != NULL;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: %s <extracted FMU folder> <modelIdentifier> <instantiationToken> <vr of time>\n", argv[0]);
        return 2;
    }
    const char *id = argv[2], *token = argv[3];
    const fmi3ValueReference vr_time = (fmi3ValueReference)strtoul(argv[4], NULL, 10);
    char dir[4096], path[4200], res[4300];
    if (!realpath(argv[1], dir)) {
        fprintf(stderr, "no such folder: %s\n", argv[1]);
        return 2;
    }
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, id);
    snprintf(res, sizeof res, "%s/resources/", dir); /* FMI 3.0: a path, with the separator */

    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        return 1;
    }
    struct fmi3_api api;
    int resolved = resolve_all(lib, &api);
    if (resolved < 0) {
        dlclose(lib);
        return 1;
    }
    printf("resolved the %d functions of fmi3Functions.h\n", resolved);
    CHECK(strcmp(api.fmi3GetVersion(), fmi3Version) == 0, "version %s", api.fmi3GetVersion());

    /* Other interface types, event mode, a wrong token: NULL and a message each. */
    int before = errors_logged;
    CHECK(api.fmi3InstantiateModelExchange("c_abi", token, res, fmi3False, fmi3False, NULL, log_message) == NULL &&
              one_error_naming(before, "fmi3InstantiateModelExchange"),
          "Model Exchange must be refused: '%s'", last_error);
    before = errors_logged;
    CHECK(api.fmi3InstantiateScheduledExecution("c_abi", token, res, fmi3False, fmi3False, NULL, log_message, NULL,
                                                NULL, NULL) == NULL &&
              one_error_naming(before, "fmi3InstantiateScheduledExecution"),
          "Scheduled Execution must be refused: '%s'", last_error);
    before = errors_logged;
    CHECK(api.fmi3InstantiateCoSimulation("c_abi", token, res, fmi3False, fmi3False, fmi3True, fmi3False, NULL, 0,
                                          NULL, log_message, NULL) == NULL &&
              one_error_naming(before, "eventModeUsed"),
          "event mode must be refused: '%s'", last_error);
    before = errors_logged;
    CHECK(api.fmi3InstantiateCoSimulation("c_abi", "{not-the-token}", res, fmi3False, fmi3False, fmi3False,
                                          fmi3False, NULL, 0, NULL, log_message, NULL) == NULL &&
              one_error_naming(before, "instantiationToken"),
          "a wrong token must be refused: '%s'", last_error);

    fmi3Instance c = api.fmi3InstantiateCoSimulation("c_abi", token, res, fmi3False, fmi3False, fmi3False, fmi3True,
                                                     NULL, 0, NULL, log_message, NULL);
    CHECK(c != NULL, "instantiate");
    if (!c) return 1;
    const fmi3String cats[] = {"logEvents"};
    CHECK(api.fmi3SetDebugLogging(c, fmi3True, 1, cats) == fmi3OK, "setDebugLogging");

    fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;
    fmi3Float64 last = -1.0;
    before = errors_logged;
    CHECK(api.fmi3DoStep(c, 0.0, 1.0, fmi3True, &event, &terminate, &early, &last) == fmi3Error &&
              one_error_naming(before, "illegal call sequence"),
          "doStep before init: '%s'", last_error);
    CHECK(api.fmi3Reset(c) == fmi3OK, "reset after error");

    int battery = strcmp(id, "Battery") == 0;
    const fmi3ValueReference vr_i = 20, vr_soc = 30, vr_limit = 38, vr_n = 2, vr_table = 10;
    const double current = 20.0, h = 0.5;
    if (battery) CHECK(api.fmi3SetFloat64(c, &vr_i, 1, &current, 1) == fmi3OK, "setFloat64 i_batt");
    CHECK(api.fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3True, 100.0) == fmi3OK, "enterInit");
    CHECK(api.fmi3ExitInitializationMode(c) == fmi3OK, "exitInit");

    double t = 0.0;
    for (int k = 0; k < 100; k++, t += h) {
        event = terminate = early = fmi3True;
        CHECK(api.fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last) == fmi3OK && !event && !terminate &&
                  !early && last == t + h,
              "doStep at %g: event %d terminate %d early %d last %g", t, event, terminate, early, last);
    }
    double now = -1.0;
    CHECK(api.fmi3GetFloat64(c, &vr_time, 1, &now, 1) == fmi3OK && now == 50.0, "time %g", now);

    fmi3FMUState state = NULL;
    CHECK(api.fmi3GetFMUState(c, &state) == fmi3OK && state != NULL, "getFMUState");
    size_t size = 0;
    CHECK(api.fmi3SerializedFMUStateSize(c, state, &size) == fmi3OK && size > 0, "serializedFMUStateSize");
    fmi3Byte *bytes = malloc(size);
    CHECK(api.fmi3SerializeFMUState(c, state, bytes, size) == fmi3OK, "serializeFMUState");

    double soc_end = 0.0, soc_again = 0.0;
    if (battery) {
        double soc = 0.0;
        api.fmi3GetFloat64(c, &vr_soc, 1, &soc, 1);
        double expected = 0.6 - current * 50.0 / (3600.0 * 6.2);
        CHECK(fabs(soc - expected) < 1e-12, "SOC %.15g, eq. 2.17 gives %.15g", soc, expected);
        fmi3Int32 n = 0;
        CHECK(api.fmi3GetInt32(c, &vr_n, 1, &n, 1) == fmi3OK && n == 38, "n_modules");
        fmi3Boolean limit = fmi3True;
        CHECK(api.fmi3GetBoolean(c, &vr_limit, 1, &limit, 1) == fmi3OK && limit == fmi3False, "limit_active");
        fmi3String table = NULL;
        CHECK(api.fmi3GetString(c, &vr_table, 1, &table, 1) == fmi3OK && table && strstr(table, ".csv"), "ocv_table");
        fmi3Int64 wide = 0;
        before = errors_logged;
        CHECK(api.fmi3GetInt64(c, &vr_n, 1, &wide, 1) == fmi3Error && one_error_naming(before, "not a Enumeration"),
              "getInt64 of an Int32: '%s'", last_error);
        CHECK(api.fmi3SetFMUState(c, state) == fmi3OK, "setFMUState after the error");
    }
    for (int k = 0; k < 20; k++, t += h) api.fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last);
    if (battery) api.fmi3GetFloat64(c, &vr_soc, 1, &soc_end, 1);

    fmi3FMUState restored = NULL;
    CHECK(api.fmi3DeserializeFMUState(c, bytes, size, &restored) == fmi3OK && restored != NULL, "deserialize");
    CHECK(api.fmi3SetFMUState(c, restored) == fmi3OK, "setFMUState");
    t = 50.0;
    for (int k = 0; k < 20; k++, t += h) api.fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last);
    CHECK(last == 60.0, "lastSuccessfulTime %g after the restored run", last);
    if (battery) {
        api.fmi3GetFloat64(c, &vr_soc, 1, &soc_again, 1);
        CHECK(soc_again == soc_end, "restored run %.17g differs from %.17g", soc_again, soc_end);
    }
    bytes[size / 2] ^= 0x5a;
    fmi3FMUState junk = NULL;
    CHECK(api.fmi3DeserializeFMUState(c, bytes, size, &junk) == fmi3Error && junk == NULL, "corrupted state accepted");
    free(bytes);
    CHECK(api.fmi3Reset(c) == fmi3OK, "reset after the corrupted state");
    CHECK(api.fmi3FreeFMUState(c, &state) == fmi3OK && state == NULL, "freeFMUState");
    CHECK(api.fmi3FreeFMUState(c, &restored) == fmi3OK, "freeFMUState 2");

    /* Typed access by nValues: none with no value reference; a count mismatch is an error. */
    CHECK(api.fmi3EnterInitializationMode(c, fmi3False, 0, 0, fmi3False, 0) == fmi3OK, "init 2");
    CHECK(api.fmi3GetFloat32(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetFloat32(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetInt8(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetInt8(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetUInt8(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetUInt8(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetInt16(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetInt16(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetUInt16(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetUInt16(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetUInt32(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetUInt32(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetInt64(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetInt64(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetUInt64(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetUInt64(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3GetBinary(c, NULL, 0, NULL, NULL, 0) == fmi3OK &&
              api.fmi3SetBinary(c, NULL, 0, NULL, NULL, 0) == fmi3OK && api.fmi3GetClock(c, NULL, 0, NULL) == fmi3OK &&
              api.fmi3SetClock(c, NULL, 0, NULL) == fmi3OK && api.fmi3SetInt32(c, NULL, 0, NULL, 0) == fmi3OK &&
              api.fmi3SetBoolean(c, NULL, 0, NULL, 0) == fmi3OK && api.fmi3SetString(c, NULL, 0, NULL, 0) == fmi3OK,
          "a get or set of no value reference is a no-op");
    double two[2];
    before = errors_logged;
    CHECK(api.fmi3GetFloat64(c, &vr_time, 1, two, 2) == fmi3Error && one_error_naming(before, "nValues = 2"),
          "nValues mismatch: '%s'", last_error);
    CHECK(api.fmi3Reset(c) == fmi3OK, "reset");
    float f32 = 0;
    before = errors_logged;
    CHECK(api.fmi3GetFloat32(c, &vr_time, 1, &f32, 1) == fmi3Error && one_error_naming(before, "not a Float32"),
          "getFloat32 of time: '%s'", last_error);
    CHECK(api.fmi3Reset(c) == fmi3OK, "reset");

    /* Every function these FMUs do not support: fmi3Error and one message naming the instance
     * and the function; fmi3Reset takes the instance back; a NULL instance is an error too. */
    fmi3Float64 x[2] = {0.0, 0.0};
    fmi3UInt64 u[2] = {0, 0};
    size_t n = 0, idx[1] = {0};
    fmi3ValueReference vrs[1] = {0};
    fmi3Int32 order = 1;
    fmi3DependencyKind kind[1];
    fmi3IntervalQualifier q[1];
    fmi3Boolean b[6] = {0};
#define EXPECT_UNSUPPORTED(fn, call_c, call_null)                                                     \
    do {                                                                                            \
        before = errors_logged;                                                                     \
        CHECK((call_c) == fmi3Error && one_error_naming(before, fn) && strstr(last_error, "not supported"), \
              "%s must be fmi3Error with a message: '%s'", fn, last_error);                         \
        CHECK(api.fmi3Reset(c) == fmi3OK, "reset after %s", fn);                                    \
        CHECK((call_null) == fmi3Error, "%s with a NULL instance", fn);                             \
    } while (0)
#define U(f, ...) EXPECT_UNSUPPORTED(#f, api.f(c, ##__VA_ARGS__), api.f(NULL, ##__VA_ARGS__))
    U(fmi3EnterEventMode);
    U(fmi3EnterStepMode);
    U(fmi3EvaluateDiscreteStates);
    U(fmi3UpdateDiscreteStates, &b[0], &b[1], &b[2], &b[3], &b[4], &x[0]);
    U(fmi3GetNumberOfVariableDependencies, 0, &n);
    U(fmi3GetVariableDependencies, 0, idx, vrs, idx, kind, 1);
    U(fmi3GetDirectionalDerivative, vrs, 1, vrs, 1, x, 1, x, 1);
    U(fmi3GetAdjointDerivative, vrs, 1, vrs, 1, x, 1, x, 1);
    U(fmi3EnterConfigurationMode);
    U(fmi3ExitConfigurationMode);
    U(fmi3GetIntervalDecimal, vrs, 1, x, q);
    U(fmi3GetIntervalFraction, vrs, 1, u, u, q);
    U(fmi3GetShiftDecimal, vrs, 1, x);
    U(fmi3GetShiftFraction, vrs, 1, u, u);
    U(fmi3SetIntervalDecimal, vrs, 1, x);
    U(fmi3SetIntervalFraction, vrs, 1, u, u);
    U(fmi3SetShiftDecimal, vrs, 1, x);
    U(fmi3SetShiftFraction, vrs, 1, u, u);
    U(fmi3EnterContinuousTimeMode);
    U(fmi3CompletedIntegratorStep, fmi3True, &b[0], &b[1]);
    U(fmi3SetTime, 1.0);
    U(fmi3SetContinuousStates, x, 1);
    U(fmi3GetContinuousStateDerivatives, x, 1);
    U(fmi3GetEventIndicators, x, 1);
    U(fmi3GetContinuousStates, x, 1);
    U(fmi3GetNominalsOfContinuousStates, x, 1);
    U(fmi3GetNumberOfEventIndicators, &n);
    U(fmi3GetNumberOfContinuousStates, &n);
    U(fmi3GetOutputDerivatives, vrs, 1, &order, x, 1);
    U(fmi3ActivateModelPartition, 0, 0.0);
#undef U
#undef EXPECT_UNSUPPORTED
    CHECK(x[0] == 0.0 && x[1] == 0.0 && n == 0 && u[0] == 0 && !b[0] && !b[1] && !b[4],
          "an unsupported function wrote to its arguments");

    /* NULL arguments are errors, not crashes. */
    const fmi3Float64 one = 1.0;
    CHECK(api.fmi3SetFloat64(c, NULL, 1, &one, 1) == fmi3Error, "NULL vr array");
    CHECK(api.fmi3Reset(c) == fmi3OK, "reset");
    CHECK(api.fmi3EnterInitializationMode(c, fmi3False, 0, 0, fmi3False, 0) == fmi3OK &&
              api.fmi3ExitInitializationMode(c) == fmi3OK, "init 3");
    before = errors_logged;
    CHECK(api.fmi3DoStep(c, 0.0, 1.0, fmi3True, &event, NULL, &early, &last) == fmi3Error &&
              one_error_naming(before, "terminateSimulation is NULL"),
          "a NULL output argument: '%s'", last_error);
    CHECK(api.fmi3Reset(c) == fmi3OK, "reset");
    CHECK(api.fmi3GetFloat64(NULL, &vr_time, 1, x, 1) == fmi3Error, "NULL instance");

    CHECK(api.fmi3EnterInitializationMode(c, fmi3False, 0, 0, fmi3False, 0) == fmi3OK &&
              api.fmi3ExitInitializationMode(c) == fmi3OK, "init 4");
    CHECK(api.fmi3DoStep(c, 0.0, 1.0, fmi3True, &event, &terminate, &early, &last) == fmi3OK && last == 1.0, "step");
    CHECK(api.fmi3Terminate(c) == fmi3OK, "terminate");
    api.fmi3FreeInstance(c);
    api.fmi3FreeInstance(NULL);
    dlclose(lib);

    printf("%d passed, %d failed\n", checks - failures, failures);
    return failures ? 1 : 0;
}
