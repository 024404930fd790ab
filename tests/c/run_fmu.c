/* A small FMI 3.0 importer in C: loads ConeCrusher.so (ConeCrusher.dll when built for
 * Windows) from an unpacked FMU, runs a short co-simulation (CSS set to 8 mm, five steps of
 * 0.02 s, or STEPS, on the backend BACKEND when given: cpu, gpu or auto) and prints one line
 * per step: time, power, pressure, throughput, p80, holdup and the psd array. The FMU's log
 * goes to stderr (its warnings and events too when BACKEND is given). Built against the
 * FMI 3.0 headers by tests/fmu_importers.rs and, for Windows, by tests/windows_dll.rs; exits
 * non-zero on any failed call. */
#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define BINARY "binaries/x86_64-windows/ConeCrusher.dll"
/* As importers load an FMU's DLL: its own folder first for the DLLs it imports. */
static Library open_library(const char *path) {
    return LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
}
static void *symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void close_library(Library lib) { FreeLibrary(lib); }
static const char *library_error(void) { return "LoadLibraryEx failed"; }
/* Whether the module holding address `a` is still loaded (after FreeLibrary: whether the
 * library keeps itself loaded, as its threads need). */
static int still_loaded(void *a) {
    HMODULE m;
    return GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS |
                                  GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                              (LPCSTR)a, &m) != 0;
}
#else
#include <dlfcn.h>
typedef void *Library;
#define BINARY "binaries/x86_64-linux/ConeCrusher.so"
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library lib, const char *name) { return dlsym(lib, name); }
static void close_library(Library lib) { dlclose(lib); }
static const char *library_error(void) { return dlerror(); }
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

#define N_SIEVES 10

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, category, message);
}

static void *need(Library lib, const char *name) {
    void *f = symbol(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(3);
    }
    return f;
}

#define CHECK(call)                                                     \
    do {                                                                \
        fmi3Status s_ = (call);                                         \
        if (s_ > fmi3Warning) {                                         \
            fprintf(stderr, "%s failed with status %d\n", #call, (int)s_); \
            return 4;                                                   \
        }                                                               \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 3 || argc > 5) {
        fprintf(stderr, "usage: %s UNPACKED_FMU_DIR INSTANTIATION_TOKEN [STEPS [BACKEND]]\n",
                argv[0]);
        return 2;
    }
    int steps = argc >= 4 ? atoi(argv[3]) : 5;
    if (steps <= 0) {
        fprintf(stderr, "STEPS must be a positive number, got %s\n", argv[3]);
        return 2;
    }
    char so[4096], res[4096];
    snprintf(so, sizeof so, "%s/" BINARY, argv[1]);
    snprintf(res, sizeof res, "%s/resources/", argv[1]);
    Library lib = open_library(so);
    if (!lib) {
        fprintf(stderr, "loading %s: %s\n", so, library_error());
        return 3;
    }
    fmi3GetVersionTYPE *getVersion = (fmi3GetVersionTYPE *)need(lib, "fmi3GetVersion");
    fmi3InstantiateCoSimulationTYPE *instantiate =
        (fmi3InstantiateCoSimulationTYPE *)need(lib, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enterInit =
        (fmi3EnterInitializationModeTYPE *)need(lib, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exitInit =
        (fmi3ExitInitializationModeTYPE *)need(lib, "fmi3ExitInitializationMode");
    fmi3SetFloat64TYPE *setFloat64 = (fmi3SetFloat64TYPE *)need(lib, "fmi3SetFloat64");
    fmi3SetStringTYPE *setString = (fmi3SetStringTYPE *)need(lib, "fmi3SetString");
    fmi3GetFloat64TYPE *getFloat64 = (fmi3GetFloat64TYPE *)need(lib, "fmi3GetFloat64");
    fmi3DoStepTYPE *doStep = (fmi3DoStepTYPE *)need(lib, "fmi3DoStep");
    fmi3TerminateTYPE *terminate = (fmi3TerminateTYPE *)need(lib, "fmi3Terminate");
    fmi3FreeInstanceTYPE *freeInstance = (fmi3FreeInstanceTYPE *)need(lib, "fmi3FreeInstance");

    if (strcmp(getVersion(), "3.0") != 0) {
        fprintf(stderr, "version %s\n", getVersion());
        return 5;
    }
    /* Debug logging on when a backend is named, so a fallback's reason (a warning) is shown. */
    const fmi3Boolean logging = argc == 5 ? fmi3True : fmi3False;
    fmi3Instance inst = instantiate("c-importer", argv[2], res, fmi3False, logging, fmi3False,
                                    fmi3False, NULL, 0, NULL, logger, NULL);
    if (!inst) {
        fprintf(stderr, "instantiation failed\n");
        return 6;
    }
    const fmi3ValueReference css = 1;
    const fmi3Float64 css_mm = 8.0;
    CHECK(setFloat64(inst, &css, 1, &css_mm, 1));
    if (argc == 5) {
        const fmi3ValueReference backend = 26;
        const fmi3String name = argv[4];
        CHECK(setString(inst, &backend, 1, &name, 1));
    }
    CHECK(enterInit(inst, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(exitInit(inst));
    const fmi3ValueReference outs[] = {0, 10, 11, 12, 13, 14, 15};
    fmi3Float64 v[6 + N_SIEVES];
    double t = 0.0, h = 0.02;
    for (int k = 0; k < steps; k++) {
        fmi3Boolean event, term, early;
        fmi3Float64 last;
        CHECK(doStep(inst, t, h, fmi3True, &event, &term, &early, &last));
        t += h;
        CHECK(getFloat64(inst, outs, 7, v, 6 + N_SIEVES));
        for (int i = 0; i < 6 + N_SIEVES; i++) {
            printf(i ? ",%.17g" : "%.17g", v[i]);
        }
        printf("\n");
    }
    CHECK(terminate(inst));
    freeInstance(inst);
    close_library(lib);
#ifdef _WIN32
    fprintf(stderr, "library loaded after FreeLibrary: %s\n",
            still_loaded((void *)getVersion) ? "yes" : "no");
#endif
    return 0;
}
