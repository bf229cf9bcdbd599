/*
 * fmu_host.c - a minimal FMI 2.0 co-simulation importer with no Python in it.
 *
 * Usage:  fmu_host FMU_DIR INSTANCE_NAME STOP_TIME STEP
 *
 *   FMU_DIR        the unzipped FMU (the directory holding modelDescription.xml)
 *   INSTANCE_NAME  the name given to fmi2Instantiate
 *   STOP_TIME      end of the run [s]; the run starts at t = 0
 *   STEP           communication step h [s]; STOP_TIME must be a whole multiple of it
 *
 * It reads modelIdentifier, guid and the value references of the variables below from
 * modelDescription.xml (a tiny attribute scanner, no XML library), dlopen()s
 * binaries/linux64/<modelIdentifier>.so, resolves the fmi2 functions with dlsym, and runs
 *
 *     instantiate, setupExperiment(start 0, stop STOP_TIME), enter/exitInitializationMode,
 *     for k = 0 .. N (N = STOP_TIME / STEP, t_k = k * STEP):
 *         setReal(u_P, u_N) = u(t_k);  getReal(y, v, p_P, p_N, m_air);  print one CSV row;
 *         doStep(t_k, STEP)  (except after the last row)
 *     terminate, freeInstance, dlclose, return from main: the FMI calling sequence and
 *     nothing else.  Built with -DFMU_HOST_CALL_FINALIZE it also calls the library's
 *     finalizePythonInterpreter() before dlclose, if the library exports it (see
 *     shut_down_pythonfmu): a non-standard call some hosts make; the FMUs exit cleanly
 *     either way.
 *
 * The input sequence is fixed here (volts):
 *
 *     u_P(t) = 3 sin(2 pi t),    u_N(t) = -2 + cos(3 pi t)
 *
 * Output on stdout: a header "time,u_P,u_N,y,v,p_P,p_N,m_air", then row k holds t_k, the
 * inputs set at t_k and the outputs read at t_k, every number printed with %.17g (exact
 * round trip of an IEEE double).  Log messages of the FMU go to stderr: the instance is
 * created with loggingOn = fmi2True because pythonfmu drops every message, even the one
 * explaining a fatal error, when logging is off.
 *
 * Every FMI status is checked: anything other than fmi2OK or fmi2Warning ends the run
 * with a message naming the function, the time and the status, and exit status 1 (2 for
 * bad arguments).  After fmi2Fatal the instance is not freed: FMI 2.0 allows no further
 * call on it (and this project's master found that freeing a pythonfmu instance then crashes).
 *
 * The host does not link libpython.  A pythonfmu FMU needs the symbols of libpython in
 * the process: preload it (LD_PRELOAD=.../libpython3.X.so), otherwise dlopen fails with
 * "undefined symbol: _Py_NoneStruct" (see pneumo_fmu.fmi.hostenv).
 *
 * Build:  cc -std=c11 -Wall -Wextra -Werror -I<fmpy>/c-code -o fmu_host fmu_host.c -ldl -lm
 * (tests/fmi/test_c_host.py adds -O2 -ffp-contract=off: no fused multiply-add, so the inputs are
 * the same doubles as Python's math.sin / math.cos expressions.)
 */
#define _XOPEN_SOURCE 700

#include <ctype.h>
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define N_INPUTS 2
#define N_OUTPUTS 5
#define N_VARS (N_INPUTS + N_OUTPUTS)

/* Variables exchanged, inputs first; they must be Real with this causality. */
static const char *const VAR_NAMES[N_VARS] = {"u_P", "u_N", "y", "v", "p_P", "p_N", "m_air"};
static const char *const VAR_CAUSALITY[N_VARS] = {"input", "input", "output", "output",
                                                  "output", "output", "output"};

static const double PI = 3.14159265358979323846;

/* The fixed input sequence, in volts. */
static void input_sequence(double t, double u[N_INPUTS])
{
    u[0] = 3.0 * sin(2.0 * PI * t);
    u[1] = -2.0 + cos(3.0 * PI * t);
}

/* ---------------------------------------------------------------------------------------
 * Errors
 * ------------------------------------------------------------------------------------ */

static void fail(const char *fmt, ...)
{
    va_list ap;
    fputs("fmu_host: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static const char *status_name(fmi2Status s)
{
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "unknown status";
}

/* ---------------------------------------------------------------------------------------
 * modelDescription.xml: just enough to find modelIdentifier, guid and value references
 * ------------------------------------------------------------------------------------ */

typedef struct {
    char *model_identifier;       /* CoSimulation/@modelIdentifier */
    char *guid;                   /* fmiModelDescription/@guid */
    char *fmi_version;            /* fmiModelDescription/@fmiVersion */
    int found[N_VARS];
    fmi2ValueReference vr[N_VARS];
    char *causality[N_VARS];
    char *type[N_VARS];           /* element name of the ScalarVariable's child: "Real", ... */
} ModelDescription;

static void free_model_description(ModelDescription *md)
{
    free(md->model_identifier);
    free(md->guid);
    free(md->fmi_version);
    for (int i = 0; i < N_VARS; i++) {
        free(md->causality[i]);
        free(md->type[i]);
    }
}

static char *read_text_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fail("cannot open %s: %s", path, strerror(errno));
        return NULL;
    }
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    while (buf != NULL) {
        len += fread(buf + len, 1, cap - len - 1, f);
        if (ferror(f)) {
            fail("cannot read %s: %s", path, strerror(errno));
            free(buf);
            buf = NULL;
            break;
        }
        if (feof(f)) {
            buf[len] = '\0';
            break;
        }
        char *bigger = realloc(buf, 2 * cap);
        if (bigger == NULL)
            free(buf);
        buf = bigger;
        cap *= 2;
    }
    fclose(f);
    if (buf == NULL)
        fail("cannot read %s: out of memory", path);
    return buf;
}

/* An attribute of a start tag: name and raw value (pointers into the document). */
typedef struct {
    const char *name;
    size_t name_len;
    const char *value;
    size_t value_len;
} Attribute;

/* Read the next attribute after *cur; 1: got one, 0: end of tag, -1: malformed. */
static int next_attribute(const char **cur, Attribute *a)
{
    const char *p = *cur;
    while (isspace((unsigned char)*p))
        p++;
    if (*p == '\0' || *p == '>' || *p == '/')
        return 0;
    a->name = p;
    while (*p != '\0' && *p != '=' && *p != '>' && *p != '/' && !isspace((unsigned char)*p))
        p++;
    a->name_len = (size_t)(p - a->name);
    while (isspace((unsigned char)*p))
        p++;
    if (*p != '=')
        return -1;
    p++;
    while (isspace((unsigned char)*p))
        p++;
    if (*p != '"' && *p != '\'')
        return -1;
    const char *end = strchr(p + 1, *p);
    if (end == NULL)
        return -1;
    a->value = p + 1;
    a->value_len = (size_t)(end - a->value);
    *cur = end + 1;
    return 1;
}

static int attribute_is(const Attribute *a, const char *name)
{
    return a->name_len == strlen(name) && strncmp(a->name, name, a->name_len) == 0;
}

/* The attribute's value with the five predefined XML entities decoded (malloc'd). */
static char *attribute_value(const Attribute *a)
{
    static const char *const entities[][2] = {
        {"&amp;", "&"}, {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&apos;", "'"}};
    char *out = malloc(a->value_len + 1), *o = out;
    if (out == NULL)
        return NULL;
    for (size_t i = 0; i < a->value_len;) {
        size_t k, n = 0;
        for (k = 0; k < 5; k++) {
            n = strlen(entities[k][0]);
            if (i + n <= a->value_len && strncmp(a->value + i, entities[k][0], n) == 0)
                break;
        }
        if (k < 5) {
            *o++ = entities[k][1][0];
            i += n;
        } else {
            *o++ = a->value[i++];
        }
    }
    *o = '\0';
    return out;
}

static int var_index(const char *name)
{
    for (int i = 0; i < N_VARS; i++)
        if (strcmp(name, VAR_NAMES[i]) == 0)
            return i;
    return -1;
}

static int parse_model_description(const char *path, ModelDescription *md)
{
    char *xml = read_text_file(path);
    if (xml == NULL)
        return -1;
    int ok = 0, pending = -1; /* pending: wanted variable whose type element comes next */
    const char *p = xml;
    while ((p = strchr(p, '<')) != NULL) {
        if (strncmp(p, "<!--", 4) == 0 || strncmp(p, "<![CDATA[", 9) == 0) {
            const char *close = strstr(p, p[2] == '-' ? "-->" : "]]>");
            if (close == NULL)
                goto malformed;
            p = close + 3;
            continue;
        }
        p++;
        if (*p == '?' || *p == '!' || *p == '/')
            continue; /* declaration, DOCTYPE or end tag */
        const char *tag = p;
        while (*p != '\0' && *p != '>' && *p != '/' && !isspace((unsigned char)*p))
            p++;
        size_t tag_len = (size_t)(p - tag);
#define TAG_IS(s) (tag_len == strlen(s) && strncmp(tag, s, tag_len) == 0)
        int is_md = TAG_IS("fmiModelDescription"), is_cs = TAG_IS("CoSimulation");
        int is_sv = TAG_IS("ScalarVariable");
        if (pending >= 0 && (TAG_IS("Real") || TAG_IS("Integer") || TAG_IS("Boolean") ||
                             TAG_IS("String") || TAG_IS("Enumeration"))) {
            md->type[pending] = strndup(tag, tag_len);
            pending = -1;
        }
#undef TAG_IS
        if (!is_md && !is_cs && !is_sv)
            continue;
        char *name = NULL, *vr = NULL, *causality = NULL;
        Attribute a;
        int r;
        while ((r = next_attribute(&p, &a)) == 1) {
            char **slot = NULL;
            if (is_md && attribute_is(&a, "guid"))
                slot = &md->guid;
            else if (is_md && attribute_is(&a, "fmiVersion"))
                slot = &md->fmi_version;
            else if (is_cs && attribute_is(&a, "modelIdentifier"))
                slot = &md->model_identifier;
            else if (is_sv && attribute_is(&a, "name"))
                slot = &name;
            else if (is_sv && attribute_is(&a, "valueReference"))
                slot = &vr;
            else if (is_sv && attribute_is(&a, "causality"))
                slot = &causality;
            if (slot != NULL) {
                free(*slot);
                *slot = attribute_value(&a);
            }
        }
        int idx = name != NULL ? var_index(name) : -1;
        if (r < 0 || (is_sv && (name == NULL || vr == NULL))) {
            free(name);
            free(vr);
            free(causality);
            goto malformed;
        }
        if (idx >= 0) {
            char *end;
            errno = 0;
            unsigned long v = strtoul(vr, &end, 10);
            if (errno != 0 || !isdigit((unsigned char)*vr) || *end != '\0' || v > UINT_MAX) {
                fail("%s: bad valueReference \"%s\" of variable %s", path, vr, name);
                free(name);
                free(vr);
                free(causality);
                goto done;
            }
            md->found[idx] = 1;
            md->vr[idx] = (fmi2ValueReference)v;
            free(md->causality[idx]);
            /* FMI 2.0: causality defaults to "local" */
            md->causality[idx] = causality != NULL ? causality : strdup("local");
            causality = NULL;
            pending = idx;
        }
        free(name);
        free(vr);
        free(causality);
    }
    ok = 1;
    goto done;
malformed:
    fail("%s: malformed XML near offset %ld", path, (long)(p - xml));
done:
    free(xml);
    return ok ? 0 : -1;
}

static int check_model_description(const char *path, const ModelDescription *md)
{
    if (md->fmi_version == NULL || strcmp(md->fmi_version, "2.0") != 0) {
        fail("%s: fmiVersion is \"%s\", this host imports FMI 2.0 only", path,
             md->fmi_version != NULL ? md->fmi_version : "(missing)");
        return -1;
    }
    if (md->guid == NULL) {
        fail("%s: no guid", path);
        return -1;
    }
    if (md->model_identifier == NULL) {
        fail("%s: no CoSimulation element with a modelIdentifier", path);
        return -1;
    }
    for (int i = 0; i < N_VARS; i++) {
        if (!md->found[i]) {
            fail("%s: no variable named %s", path, VAR_NAMES[i]);
            return -1;
        }
        if (md->type[i] == NULL || strcmp(md->type[i], "Real") != 0) {
            fail("%s: variable %s is %s, expected Real", path, VAR_NAMES[i],
                 md->type[i] != NULL ? md->type[i] : "untyped");
            return -1;
        }
        if (strcmp(md->causality[i], VAR_CAUSALITY[i]) != 0) {
            fail("%s: variable %s has causality %s, expected %s", path, VAR_NAMES[i],
                 md->causality[i], VAR_CAUSALITY[i]);
            return -1;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------------------------------
 * The FMU's functions
 * ------------------------------------------------------------------------------------ */

typedef struct {
    fmi2GetVersionTYPE *GetVersion;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2SetRealTYPE *SetReal;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
} Fmi2Functions;

/* dlsym one function; memcpy because ISO C has no cast from void * to a function pointer. */
static int resolve(void *lib, const char *so_path, const char *name, void *fn, size_t size)
{
    dlerror();
    void *sym = dlsym(lib, name);
    const char *err = dlerror();
    if (sym == NULL || err != NULL) {
        fail("%s does not export %s: %s", so_path, name, err != NULL ? err : "NULL symbol");
        return -1;
    }
    memcpy(fn, &sym, size);
    return 0;
}

static int resolve_all(void *lib, const char *so_path, Fmi2Functions *f)
{
#define RESOLVE(x) \
    if (resolve(lib, so_path, "fmi2" #x, &f->x, sizeof f->x) != 0) \
        return -1
    RESOLVE(GetVersion);
    RESOLVE(Instantiate);
    RESOLVE(FreeInstance);
    RESOLVE(SetupExperiment);
    RESOLVE(EnterInitializationMode);
    RESOLVE(ExitInitializationMode);
    RESOLVE(Terminate);
    RESOLVE(SetReal);
    RESOLVE(GetReal);
    RESOLVE(DoStep);
#undef RESOLVE
    return 0;
}

/* pythonfmu's non-standard hook, for -DFMU_HOST_CALL_FINALIZE.  pythonfmu 0.7.0's Linux
   binary keeps the embedded interpreter in a global std::shared_ptr and also resets that
   pointer from an __attribute__((destructor)) function, finalizePythonInterpreter().  The
   library cannot be unloaded (dlclose leaves it mapped), so both run at process exit, the C++
   static destructor first: the ELF destructor then writes to the freed control block
   (valgrind: "Invalid read ... in finalizePythonInterpreter, inside a block free'd by
   __run_exit_handlers"), which could abort a host after the run ("free(): corrupted unsorted
   chunks").  This project's FMUs register the hook with the C library's exit handlers
   themselves (pneumo_fmu.fmi.pythonfmu_exit), so a host needs no call outside FMI; a host
   that calls the exported finalizePythonInterpreter() once every instance is freed, as this
   build does, exits cleanly too.  Other FMUs do not export the symbol. */
#ifdef FMU_HOST_CALL_FINALIZE
static void shut_down_pythonfmu(void *lib)
{
    void (*finalize)(void);
    void *sym = dlsym(lib, "finalizePythonInterpreter");
    if (sym == NULL)
        return;
    memcpy(&finalize, &sym, sizeof finalize);
    finalize();
}
#endif

/* pythonfmu passes fully formatted messages (which may contain '%'), so the message is
   printed verbatim rather than used as a printf format. */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] %s%s%s: %s\n", instance != NULL ? instance : "?", status_name(status),
            category != NULL && *category != '\0' ? " " : "", category != NULL ? category : "",
            message != NULL ? message : "");
}

/* file:// URI of an absolute path, percent-encoding what RFC 3986 does not allow in a path
   (as fmpy's Path.as_uri() does). */
static char *file_uri(const char *abs_path)
{
    static const char *const hex = "0123456789ABCDEF";
    char *uri = malloc(strlen("file://") + 3 * strlen(abs_path) + 1), *o;
    if (uri == NULL)
        return NULL;
    o = uri + sprintf(uri, "file://");
    for (const unsigned char *c = (const unsigned char *)abs_path; *c != '\0'; c++) {
        if (isalnum(*c) || strchr("/-._~", *c) != NULL) {
            *o++ = (char)*c;
        } else {
            *o++ = '%';
            *o++ = hex[*c >> 4];
            *o++ = hex[*c & 15];
        }
    }
    *o = '\0';
    return uri;
}

static int parse_double(const char *text, const char *what, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(text, &end);
    if (errno != 0 || end == text || *end != '\0' || !isfinite(*out)) {
        fail("%s must be a finite number, got \"%s\"", what, text);
        return -1;
    }
    return 0;
}

/* ---------------------------------------------------------------------------------------
 * main
 * ------------------------------------------------------------------------------------ */

int main(int argc, char **argv)
{
    if (argc != 5) {
        fprintf(stderr, "usage: %s FMU_DIR INSTANCE_NAME STOP_TIME STEP\n",
                argc > 0 ? argv[0] : "fmu_host");
        return 2;
    }
    const char *instance_name = argv[2];
    double stop_time, step;
    if (parse_double(argv[3], "STOP_TIME", &stop_time) != 0 ||
        parse_double(argv[4], "STEP", &step) != 0)
        return 2;
    if (!(step > 0.0) || !(stop_time > 0.0)) {
        fail("STOP_TIME and STEP must be positive, got %g and %g", stop_time, step);
        return 2;
    }
    double n_real = round(stop_time / step);
    if (n_real < 1.0 || n_real > 1e9 || fabs(n_real * step - stop_time) > 1e-9 * stop_time) {
        fail("STOP_TIME %g is not a whole multiple (1 to 1e9) of STEP %g", stop_time, step);
        return 2;
    }
    long n_steps = (long)n_real;

    int rc = 1;
    char fmu_dir[PATH_MAX], md_path[PATH_MAX + 32], so_path[PATH_MAX + 64];
    char res_path[PATH_MAX + 16];
    char *resource_uri = NULL;
    ModelDescription md;
    memset(&md, 0, sizeof md);
    void *lib = NULL;
    fmi2Component c = NULL;
    int fatal = 0;
    Fmi2Functions fmi;
    double t = 0.0;

    if (realpath(argv[1], fmu_dir) == NULL) {
        fail("FMU directory %s: %s", argv[1], strerror(errno));
        goto cleanup;
    }
    snprintf(md_path, sizeof md_path, "%s/modelDescription.xml", fmu_dir);
    if (parse_model_description(md_path, &md) != 0 || check_model_description(md_path, &md) != 0)
        goto cleanup;
    snprintf(so_path, sizeof so_path, "%s/binaries/linux64/%s.so", fmu_dir, md.model_identifier);
    snprintf(res_path, sizeof res_path, "%s/resources", fmu_dir);
    resource_uri = file_uri(res_path);
    if (resource_uri == NULL) {
        fail("out of memory");
        goto cleanup;
    }

    lib = dlopen(so_path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fail("dlopen failed: %s", dlerror());
        goto cleanup;
    }
    if (resolve_all(lib, so_path, &fmi) != 0)
        goto cleanup;
    if (strcmp(fmi.GetVersion(), "2.0") != 0) {
        fail("fmi2GetVersion returned \"%s\", expected \"2.0\"", fmi.GetVersion());
        goto cleanup;
    }

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    c = fmi.Instantiate(instance_name, fmi2CoSimulation, md.guid, resource_uri, &callbacks,
                        fmi2False, fmi2True);
    if (c == NULL) {
        fail("fmi2Instantiate returned NULL (instance %s, resources %s)", instance_name,
             resource_uri);
        goto cleanup;
    }

    fmi2Status s;
    const char *function;
#define CALL(name, args)                                 \
    do {                                                 \
        function = "fmi2" #name;                         \
        s = fmi.name args;                               \
        if (s != fmi2OK && s != fmi2Warning)             \
            goto fmi_failed;                             \
    } while (0)

    CALL(SetupExperiment, (c, fmi2False, 0.0, 0.0, fmi2True, stop_time));
    CALL(EnterInitializationMode, (c));
    CALL(ExitInitializationMode, (c));

    printf("time");
    for (int i = 0; i < N_VARS; i++)
        printf(",%s", VAR_NAMES[i]);
    printf("\n");
    for (long k = 0; k <= n_steps; k++) {
        double u[N_INPUTS], out[N_OUTPUTS];
        t = (double)k * step;
        input_sequence(t, u);
        CALL(SetReal, (c, md.vr, N_INPUTS, u));
        CALL(GetReal, (c, md.vr + N_INPUTS, N_OUTPUTS, out));
        printf("%.17g", t);
        for (int i = 0; i < N_INPUTS; i++)
            printf(",%.17g", u[i]);
        for (int i = 0; i < N_OUTPUTS; i++)
            printf(",%.17g", out[i]);
        printf("\n");
        if (k < n_steps)
            CALL(DoStep, (c, t, step, fmi2True));
    }
    CALL(Terminate, (c));
#undef CALL

    if (fflush(stdout) != 0 || ferror(stdout)) {
        fail("writing the results failed");
        goto cleanup;
    }
    rc = 0;
    goto cleanup;

fmi_failed:
    fail("%s at t = %.17g returned %s", function, t, status_name(s));
    fatal = s == fmi2Fatal;
cleanup:
    if (c != NULL && !fatal)
        fmi.FreeInstance(c);
#ifdef FMU_HOST_CALL_FINALIZE
    if (lib != NULL)
        shut_down_pythonfmu(lib);
#endif
    if (lib != NULL && dlclose(lib) != 0) {
        fail("dlclose failed: %s", dlerror());
        rc = 1;
    }
    free(resource_uri);
    free_model_description(&md);
    return rc;
}
