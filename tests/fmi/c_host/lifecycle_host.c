/*
 * lifecycle_host.c - an FMI 2.0 / 3.0 co-simulation importer that does only the calling
 * sequence, then exits the way a tool does: return from main.
 *
 * Usage:  lifecycle_host [-n CYCLES] [-p INSTANCES] [-k STEPS] [-m EVERY] [-f] [-F] FMU_DIR...
 *
 *   FMU_DIR       an unzipped FMU (the directory holding modelDescription.xml); up to 8, all
 *                 loaded first, then run one after the other
 *   -n CYCLES     how many times the whole sequence runs (default 1)
 *   -p INSTANCES  instances alive at the same time in each cycle (default 1)
 *   -k STEPS      doSteps of 1 ms per instance (default 10; 0: none)
 *   -m EVERY      print "rss_kib CYCLE KIB" (resident set size from /proc/self/statm) on
 *                 stdout after cycle 0 and every EVERY cycles (default 0: never)
 *   -f            end with one more instance (of the last FMU) driven into Fatal (EnterInitializationMode
 *                 called again in step mode, which no state allows), then not freed: FMI
 *                 allows no call on an instance after Fatal
 *   -F            call the library's finalizePythonInterpreter() after the last
 *                 freeInstance, if it exports it (pythonfmu's own hook, not part of FMI)
 *
 * It reads fmiVersion, the guid (FMI 2) or instantiationToken (FMI 3) and the co-simulation
 * modelIdentifier from modelDescription.xml by a plain attribute search, dlopen()s
 * binaries/linux64/<id>.so (FMI 2) or binaries/x86_64-linux/<id>.so (FMI 3), and per
 * instance runs
 *
 *     FMI 2: instantiate, setupExperiment(0, stop), enter/exitInitializationMode,
 *            doStep x STEPS, terminate, freeInstance
 *     FMI 3: instantiateCoSimulation, enterInitializationMode(0, stop),
 *            exitInitializationMode, doStep x STEPS, terminate, freeInstance
 *
 * then dlclose()s the libraries (as FMI Library does) and returns 0 from main, so the C
 * library's exit handlers and the libraries' destructors run as in any tool.  A status
 * other than OK or Warning ends the run with a message and exit status 1 (2: bad arguments,
 * 3: the Fatal asked for by -f did not happen).  The FMU's log messages go to stderr.
 *
 * Build:  cc -std=c11 -Wall -Wextra -Werror -I<fmpy>/c-code -o lifecycle_host \
 *            lifecycle_host.c -ldl
 */
#define _XOPEN_SOURCE 700

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define STEP 1e-3
#define MAX_INSTANCES 64
#define MAX_FMUS 8

static void fail(const char *what, const char *detail)
{
    fprintf(stderr, "lifecycle_host: %s%s%s\n", what, detail != NULL ? ": " : "",
            detail != NULL ? detail : "");
}

/* ---------------------------------------------------------------------------------------
 * modelDescription.xml: the value of one attribute of the first <element ...> start tag
 * ------------------------------------------------------------------------------------ */

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    size_t cap = 1 << 20, len;
    char *buf = malloc(cap + 1);
    if (buf != NULL) {
        len = fread(buf, 1, cap, f);
        buf[len] = '\0';
    }
    fclose(f);
    return buf;
}

static char *attribute(const char *xml, const char *element, const char *name)
{
    char open[64], key[64];
    snprintf(open, sizeof open, "<%s", element);
    snprintf(key, sizeof key, "%s=\"", name);
    const char *tag = strstr(xml, open);
    if (tag == NULL)
        return NULL;
    const char *end = strchr(tag, '>');
    for (const char *p = strstr(tag, key); p != NULL && p < end; p = strstr(p + 1, key)) {
        if (p[-1] != ' ' && p[-1] != '\n' && p[-1] != '\t')
            continue;
        const char *value = p + strlen(key), *close = strchr(value, '"');
        return close != NULL ? strndup(value, (size_t)(close - value)) : NULL;
    }
    return NULL;
}

/* ---------------------------------------------------------------------------------------
 * The FMU's functions
 * ------------------------------------------------------------------------------------ */

typedef struct {
    int fmi3;
    void *lib;
    /* FMI 2 */
    fmi2InstantiateTYPE *Instantiate2;
    fmi2SetupExperimentTYPE *SetupExperiment2;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode2;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode2;
    fmi2DoStepTYPE *DoStep2;
    fmi2TerminateTYPE *Terminate2;
    fmi2FreeInstanceTYPE *FreeInstance2;
    /* FMI 3 */
    fmi3InstantiateCoSimulationTYPE *Instantiate3;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode3;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode3;
    fmi3DoStepTYPE *DoStep3;
    fmi3TerminateTYPE *Terminate3;
    fmi3FreeInstanceTYPE *FreeInstance3;
    /* both */
    char *token;                   /* guid or instantiationToken */
    char resource[PATH_MAX + 32];  /* FMI 2: file URI, FMI 3: path ending in '/' */
} Fmu;

static int resolve(void *lib, const char *name, void *fn, size_t size)
{
    void *sym = dlsym(lib, name);
    if (sym == NULL) {
        fail("missing function", name);
        return -1;
    }
    memcpy(fn, &sym, size); /* ISO C has no cast from void * to a function pointer */
    return 0;
}

#define RESOLVE(field, name) resolve(fmu->lib, name, &fmu->field, sizeof fmu->field)

static int resolve_all(Fmu *fmu)
{
    if (fmu->fmi3)
        return RESOLVE(Instantiate3, "fmi3InstantiateCoSimulation") |
               RESOLVE(EnterInitializationMode3, "fmi3EnterInitializationMode") |
               RESOLVE(ExitInitializationMode3, "fmi3ExitInitializationMode") |
               RESOLVE(DoStep3, "fmi3DoStep") | RESOLVE(Terminate3, "fmi3Terminate") |
               RESOLVE(FreeInstance3, "fmi3FreeInstance");
    return RESOLVE(Instantiate2, "fmi2Instantiate") |
           RESOLVE(SetupExperiment2, "fmi2SetupExperiment") |
           RESOLVE(EnterInitializationMode2, "fmi2EnterInitializationMode") |
           RESOLVE(ExitInitializationMode2, "fmi2ExitInitializationMode") |
           RESOLVE(DoStep2, "fmi2DoStep") | RESOLVE(Terminate2, "fmi2Terminate") |
           RESOLVE(FreeInstance2, "fmi2FreeInstance");
}

static void logger2(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] status %d %s: %s\n", instance != NULL ? instance : "?", (int)status,
            category != NULL ? category : "", message != NULL ? message : "");
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message)
{
    (void)env;
    fprintf(stderr, "[fmi3] status %d %s: %s\n", (int)status, category != NULL ? category : "",
            message != NULL ? message : "");
}

static const fmi2CallbackFunctions callbacks2 = {logger2, calloc, free, NULL, NULL};

static void *instantiate(const Fmu *fmu, const char *name)
{
    if (fmu->fmi3)
        return fmu->Instantiate3(name, fmu->token, fmu->resource, fmi3False, fmi3True,
                                 fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
    return fmu->Instantiate2(name, fmi2CoSimulation, fmu->token, fmu->resource, &callbacks2,
                             fmi2False, fmi2True);
}

/* 0: OK or Warning; else the status (FMI 2 and 3 number them alike up to Fatal = 4). */
static int check(int status, const char *function)
{
    if (status <= 1)
        return 0;
    fprintf(stderr, "lifecycle_host: %s returned status %d\n", function, status);
    return status;
}

static int initialize(const Fmu *fmu, void *c, double stop)
{
    if (fmu->fmi3)
        return check(fmu->EnterInitializationMode3(c, fmi3False, 0.0, 0.0, fmi3True, stop),
                     "fmi3EnterInitializationMode") ||
               check(fmu->ExitInitializationMode3(c), "fmi3ExitInitializationMode");
    return check(fmu->SetupExperiment2(c, fmi2False, 0.0, 0.0, fmi2True, stop),
                 "fmi2SetupExperiment") ||
           check(fmu->EnterInitializationMode2(c), "fmi2EnterInitializationMode") ||
           check(fmu->ExitInitializationMode2(c), "fmi2ExitInitializationMode");
}

static int do_step(const Fmu *fmu, void *c, double t)
{
    if (fmu->fmi3) {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        return check(fmu->DoStep3(c, t, STEP, fmi3True, &event, &terminate, &early, &last),
                     "fmi3DoStep");
    }
    return check(fmu->DoStep2(c, t, STEP, fmi2True), "fmi2DoStep");
}

static int terminate(const Fmu *fmu, void *c)
{
    return fmu->fmi3 ? check(fmu->Terminate3(c), "fmi3Terminate")
                     : check(fmu->Terminate2(c), "fmi2Terminate");
}

static void free_instance(const Fmu *fmu, void *c)
{
    if (fmu->fmi3)
        fmu->FreeInstance3(c);
    else
        fmu->FreeInstance2(c);
}

/* Resident set size [KiB], or -1. */
static long rss_kib(void)
{
    long size, resident;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f == NULL)
        return -1;
    int n = fscanf(f, "%ld %ld", &size, &resident);
    fclose(f);
    return n == 2 ? resident * (sysconf(_SC_PAGESIZE) / 1024) : -1;
}

static long parse_count(const char *text, long max)
{
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    return errno == 0 && end != text && *end == '\0' && v >= 0 && v <= max ? v : -1;
}

/* One cycle: `n` instances alive together, each initialised and stepped, then all freed. */
static int run_cycle(const Fmu *fmu, long cycle, long n, long steps)
{
    void *inst[MAX_INSTANCES] = {NULL};
    char name[64];
    int rc = 0;
    for (long i = 0; i < n && rc == 0; i++) {
        snprintf(name, sizeof name, "c%ld_i%ld", cycle, i);
        inst[i] = instantiate(fmu, name);
        if (inst[i] == NULL) {
            fail("instantiate returned NULL", name);
            rc = 1;
        } else if (initialize(fmu, inst[i], (double)(steps > 0 ? steps : 1) * STEP) != 0) {
            rc = 1;
        }
    }
    for (long k = 0; k < steps && rc == 0; k++)
        for (long i = 0; i < n && rc == 0; i++)
            rc = do_step(fmu, inst[i], (double)k * STEP) != 0;
    for (long i = 0; i < n && rc == 0; i++)
        rc = terminate(fmu, inst[i]) != 0;
    for (long i = 0; i < n; i++)
        if (inst[i] != NULL && rc == 0)
            free_instance(fmu, inst[i]);
    return rc;
}

/* An instance driven into Fatal; 0 when it returned Fatal (it is then left alone). */
static int run_fatal(const Fmu *fmu)
{
    void *c = instantiate(fmu, "fatal");
    if (c == NULL || initialize(fmu, c, 1.0) != 0 || do_step(fmu, c, 0.0) != 0) {
        fail("the instance meant to end in Fatal failed earlier", NULL);
        return 1;
    }
    int status = fmu->fmi3 ? fmu->EnterInitializationMode3(c, fmi3False, 0.0, 0.0, fmi3False, 0.0)
                           : fmu->EnterInitializationMode2(c);
    if (status != 4) {
        fprintf(stderr, "lifecycle_host: EnterInitializationMode in step mode returned status "
                        "%d, expected Fatal (4)\n", status);
        return 3;
    }
    fprintf(stderr, "lifecycle_host: Fatal as expected; the instance is not freed\n");
    return 0;
}

/* Read FMU_DIR's model description and dlopen its library into *fmu; 0 on success. */
static int load(const char *fmu_dir, Fmu *fmu)
{
    char dir[PATH_MAX], path[PATH_MAX + 64];
    if (realpath(fmu_dir, dir) == NULL) {
        fail(fmu_dir, strerror(errno));
        return -1;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path);
    if (xml == NULL) {
        fail(path, strerror(errno));
        return -1;
    }
    char *version = attribute(xml, "fmiModelDescription", "fmiVersion");
    fmu->fmi3 = version != NULL && strncmp(version, "3.", 2) == 0;
    fmu->token = attribute(xml, "fmiModelDescription", fmu->fmi3 ? "instantiationToken" : "guid");
    char *id = attribute(xml, "CoSimulation", "modelIdentifier");
    free(xml);
    int ok = version != NULL && fmu->token != NULL && id != NULL;
    if (!ok)
        fail(path, "no fmiVersion, guid/instantiationToken or CoSimulation modelIdentifier");
    if (ok) {
        snprintf(path, sizeof path, "%s/binaries/%s/%s.so", dir,
                 fmu->fmi3 ? "x86_64-linux" : "linux64", id);
        if (fmu->fmi3)
            snprintf(fmu->resource, sizeof fmu->resource, "%s/resources/", dir);
        else /* the test's paths need no percent-encoding */
            snprintf(fmu->resource, sizeof fmu->resource, "file://%s/resources", dir);
        fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (fmu->lib == NULL)
            fail("dlopen failed", dlerror());
        ok = fmu->lib != NULL && resolve_all(fmu) == 0;
    }
    free(version);
    free(id);
    return ok ? 0 : -1;
}

int main(int argc, char **argv)
{
    long cycles = 1, per_cycle = 1, steps = 10, every = 0;
    int fatal = 0, finalize = 0, opt;
    while ((opt = getopt(argc, argv, "n:p:k:m:fF")) != -1) {
        long *slot = opt == 'n' ? &cycles : opt == 'p' ? &per_cycle : opt == 'k' ? &steps
                   : opt == 'm' ? &every : NULL;
        if (slot != NULL) {
            long max = opt == 'p' ? MAX_INSTANCES : 100000000L;
            if ((*slot = parse_count(optarg, max)) < 0) {
                fprintf(stderr, "lifecycle_host: -%c takes a whole number from 0 to %ld, got "
                                "\"%s\"\n", opt, max, optarg);
                return 2;
            }
        } else if (opt == 'f') {
            fatal = 1;
        } else if (opt == 'F') {
            finalize = 1;
        } else {
            return 2;
        }
    }
    int n_fmus = argc - optind;
    if (n_fmus < 1 || n_fmus > MAX_FMUS) {
        fprintf(stderr, "usage: %s [-n CYCLES] [-p INSTANCES] [-k STEPS] [-m EVERY] [-f] [-F] "
                        "FMU_DIR... (1 to %d)\n", argv[0], MAX_FMUS);
        return 2;
    }

    static Fmu fmus[MAX_FMUS];
    int rc = 0;
    for (int i = 0; i < n_fmus && rc == 0; i++)
        rc = load(argv[optind + i], &fmus[i]) != 0;
    for (int i = 0; i < n_fmus && rc == 0; i++) {
        for (long n = 0; n < cycles && rc == 0; n++) {
            rc = run_cycle(&fmus[i], n, per_cycle, steps);
            if (every > 0 && rc == 0 && (n % every == 0 || n == cycles - 1))
                printf("rss_kib %ld %ld\n", n, rss_kib());
        }
    }
    if (rc == 0 && fatal)
        rc = run_fatal(&fmus[n_fmus - 1]);
    for (int i = 0; i < n_fmus; i++) {
        if (fmus[i].lib == NULL)
            continue;
        if (finalize) {
            void (*hook)(void);
            void *sym = dlsym(fmus[i].lib, "finalizePythonInterpreter");
            if (sym != NULL) {
                memcpy(&hook, &sym, sizeof hook);
                hook();
            }
        }
        if (dlclose(fmus[i].lib) != 0) {
            fail("dlclose failed", dlerror());
            rc = 1;
        }
        free(fmus[i].token);
    }
    if (fflush(stdout) != 0)
        rc = 1;
    if (rc == 0)
        fprintf(stderr, "lifecycle_host: done\n");
    return rc;
}
