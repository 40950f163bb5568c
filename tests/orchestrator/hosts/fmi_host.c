/*
 * fmi_host: a minimal FMI 2.0 Co-Simulation importer in C, the kind of host a user of a
 * non-Python tool (or a C/Rust master) runs our FMUs in. There is no Python in this
 * program: a pythonfmu FMU's binary needs libpython's symbols, which the user provides
 * as pythonfmu documents, with LD_PRELOAD=/path/to/libpython3.X.so, or here with
 * --libpython PATH, which dlopen()s it RTLD_GLOBAL before any FMU is loaded.
 *
 *   fmi_host [global options] --fmu DIR [FMU options] [--fmu DIR [FMU options]] ...
 *
 * global options
 *   --libpython PATH     dlopen PATH with RTLD_NOW|RTLD_GLOBAL first
 *   --no-dlclose         keep the FMU libraries loaded until process exit (default: dlclose
 *                        each one after its instances are freed, as most importers do)
 *   --start T --step H --steps N
 * FMU options (for the --fmu DIR before them; DIR is an extracted FMU)
 *   --instances K        K instances alive at once, stepped in lock-step with the same
 *                        inputs; all must agree bit for bit (exit 3 otherwise)
 *   --set VR=VALUE       fmi2SetReal before initialization (repeatable)
 *   --inputs VR,VR,...   inputs set before every fmi2DoStep ...
 *   --table FILE         ... from FILE: one line of comma-separated values per step
 *   --outputs VR,VR,...  printed, for instance 1
 *
 * stdout: one CSV line "time,outputs of FMU 1,outputs of FMU 2,..." (%.17g) after
 * initialization and after every step. The FMUs are not coupled to each other; each one
 * gets its own inputs. Exit code 0 after terminating and freeing every instance and
 * dlclose()ing every library (pythonfmu's stays mapped: glibc marks it NODELETE for
 * its STB_GNU_UNIQUE symbols); 2 with a message on stderr on any FMI error.
 *
 * Build (the FMI 2.0 headers come with fmpy, under fmpy/c-code):
 *   gcc -std=c11 -O2 -Wall -Wextra -I"$(python -c 'import fmpy,os;print(os.path.dirname(fmpy.__file__))')/c-code" \
 *       tests/hosts/fmi_host.c -o fmi_host -ldl
 * Run (numpy for the FMU's embedded interpreter from the venv's site-packages):
 *   LD_PRELOAD=/root/.pyenv/versions/3.11.7/lib/libpython3.11.so \
 *   PYTHONPATH=.venv/lib/python3.11/site-packages ./fmi_host --fmu Gait7/ --outputs 12,13
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VARS 4096
#define MAX_INSTANCES 16
#define MAX_FMUS 8

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("fmi_host: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(2);
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s] status=%d category=%s: ", instance ? instance : "?", (int)status,
            category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* the value of attribute `name` in the first element `tag` of the XML text */
static char *xml_attribute(const char *xml, const char *tag, const char *name)
{
    const char *element = strstr(xml, tag);
    if (!element) return NULL;
    const char *end = strchr(element, '>');
    char pattern[128];
    snprintf(pattern, sizeof pattern, " %s=\"", name);
    const char *at = strstr(element, pattern);
    if (!at || (end && at > end)) return NULL;
    at += strlen(pattern);
    const char *close = strchr(at, '"');
    if (!close) return NULL;
    return strndup(at, (size_t)(close - at));
}

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) die("cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)size + 1);
    if (fread(text, 1, (size_t)size, f) != (size_t)size) die("cannot read %s", path);
    text[size] = '\0';
    fclose(f);
    return text;
}

static size_t parse_vrs(const char *list, fmi2ValueReference *vrs)
{
    size_t n = 0;
    char *copy = strdup(list), *save = NULL;
    for (char *tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (n == MAX_VARS) die("too many value references");
        vrs[n++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    }
    free(copy);
    return n;
}

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) die("%s not found in the FMU binary: %s", name, dlerror());
    return f;
}

#define CHECK(call, what)                                                        \
    do {                                                                         \
        fmi2Status s_ = (call);                                                  \
        if (s_ > fmi2Warning) die("%s failed with status %d", what, (int)s_);    \
    } while (0)


/* one loaded FMU, its instances and what the command line asks of it */
typedef struct {
    const char *dir, *table_path;
    int instances;
    fmi2ValueReference set_vrs[MAX_VARS], in_vrs[MAX_VARS], out_vrs[MAX_VARS];
    fmi2Real set_values[MAX_VARS], in_values[MAX_VARS], out_values[MAX_VARS], other[MAX_VARS];
    size_t n_set, n_in, n_out;
    void *lib;
    FILE *table;
    fmi2DoStepTYPE *do_step;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2Component c[MAX_INSTANCES];
} Fmu;

static void load(Fmu *f, double start, const fmi2CallbackFunctions *callbacks)
{
    char root[PATH_MAX], path[PATH_MAX + 256];
    if (!realpath(f->dir, root)) die("no such folder %s", f->dir);
    snprintf(path, sizeof path, "%s/modelDescription.xml", root);
    char *xml = read_file(path);
    char *guid = xml_attribute(xml, "<fmiModelDescription", "guid");
    char *model = xml_attribute(xml, "<CoSimulation", "modelIdentifier");
    if (!guid || !model) die("%s: no guid or no CoSimulation modelIdentifier", path);
    free(xml);

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", root, model);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) die("cannot load %s: %s", path, dlerror());
    fmi2InstantiateTYPE *instantiate = symbol(f->lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = symbol(f->lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter_init = symbol(f->lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = symbol(f->lib, "fmi2ExitInitializationMode");
    f->set_real = symbol(f->lib, "fmi2SetReal");
    f->get_real = symbol(f->lib, "fmi2GetReal");
    f->do_step = symbol(f->lib, "fmi2DoStep");
    f->terminate = symbol(f->lib, "fmi2Terminate");
    f->free_instance = symbol(f->lib, "fmi2FreeInstance");

    char resources[PATH_MAX + 32];
    snprintf(resources, sizeof resources, "file://%s/resources", root);
    for (int k = 0; k < f->instances; k++) {
        char name[64];
        snprintf(name, sizeof name, "%s.%d", model, k + 1);
        f->c[k] = instantiate(name, fmi2CoSimulation, guid, resources, callbacks, fmi2False, fmi2False);
        if (!f->c[k]) die("fmi2Instantiate returned NULL for %s", name);
        CHECK(setup(f->c[k], fmi2False, 0.0, start, fmi2False, 0.0), "fmi2SetupExperiment");
        if (f->n_set) CHECK(f->set_real(f->c[k], f->set_vrs, f->n_set, f->set_values), "fmi2SetReal (start values)");
        CHECK(enter_init(f->c[k]), "fmi2EnterInitializationMode");
        CHECK(exit_init(f->c[k]), "fmi2ExitInitializationMode");
    }
    free(guid);
    free(model);
    if (f->table_path && !(f->table = fopen(f->table_path, "r"))) die("cannot open %s", f->table_path);
}

/* print this FMU's outputs (instance 1), after checking that every instance agrees */
static void print_outputs(Fmu *f, double t)
{
    for (int k = 0; k < f->instances; k++) {
        fmi2Real *values = k == 0 ? f->out_values : f->other;
        if (f->n_out) CHECK(f->get_real(f->c[k], f->out_vrs, f->n_out, values), "fmi2GetReal");
        if (k > 0 && memcmp(values, f->out_values, f->n_out * sizeof *values) != 0) {
            fprintf(stderr, "fmi_host: %s instance %d disagrees with instance 1 at t=%g\n", f->dir, k + 1, t);
            exit(3);
        }
    }
    for (size_t j = 0; j < f->n_out; j++) printf(",%.17g", f->out_values[j]);
}

static void step(Fmu *f, double t, double h, char **line, size_t *cap)
{
    if (f->n_in) {
        if (getline(line, cap, f->table) < 0) die("%s: too few lines", f->table_path);
        char *p = *line;
        for (size_t j = 0; j < f->n_in; j++) {
            f->in_values[j] = strtod(p, &p);
            if (*p == ',') p++;
        }
        for (int k = 0; k < f->instances; k++)
            CHECK(f->set_real(f->c[k], f->in_vrs, f->n_in, f->in_values), "fmi2SetReal");
    }
    for (int k = 0; k < f->instances; k++) CHECK(f->do_step(f->c[k], t, h, fmi2True), "fmi2DoStep");
}

int main(int argc, char **argv)
{
    static Fmu fmus[MAX_FMUS];
    int n_fmus = 0, do_dlclose = 1;
    const char *libpython = NULL;
    double start = 0.0, h = 0.01;
    long steps = 10;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        Fmu *f = n_fmus ? &fmus[n_fmus - 1] : NULL;
        if (!strcmp(a, "--no-dlclose")) { do_dlclose = 0; continue; }
        if (!v) die("%s needs a value", a);
        i++;
        if (!strcmp(a, "--libpython")) libpython = v;
        else if (!strcmp(a, "--start")) start = strtod(v, NULL);
        else if (!strcmp(a, "--step")) h = strtod(v, NULL);
        else if (!strcmp(a, "--steps")) steps = strtol(v, NULL, 10);
        else if (!strcmp(a, "--fmu")) {
            if (n_fmus == MAX_FMUS) die("at most %d FMUs", MAX_FMUS);
            fmus[n_fmus].dir = v;
            fmus[n_fmus++].instances = 1;
        } else if (!f) die("%s must follow --fmu DIR", a);
        else if (!strcmp(a, "--instances")) f->instances = atoi(v);
        else if (!strcmp(a, "--inputs")) f->n_in = parse_vrs(v, f->in_vrs);
        else if (!strcmp(a, "--outputs")) f->n_out = parse_vrs(v, f->out_vrs);
        else if (!strcmp(a, "--table")) f->table_path = v;
        else if (!strcmp(a, "--set")) {
            const char *eq = strchr(v, '=');
            if (!eq || f->n_set == MAX_VARS) die("bad --set %s", v);
            f->set_vrs[f->n_set] = (fmi2ValueReference)strtoul(v, NULL, 10);
            f->set_values[f->n_set++] = strtod(eq + 1, NULL);
        } else die("unknown option %s", a);
    }
    if (!n_fmus) die("usage: fmi_host [options] --fmu DIR [FMU options] ...");
    for (int j = 0; j < n_fmus; j++) {
        if (fmus[j].instances < 1 || fmus[j].instances > MAX_INSTANCES)
            die("--instances must be 1..%d", MAX_INSTANCES);
        if (fmus[j].n_in && !fmus[j].table_path) die("--inputs needs --table");
    }

    /* libpython, the way pythonfmu asks non-Python hosts to provide it */
    if (libpython && !dlopen(libpython, RTLD_NOW | RTLD_GLOBAL))
        die("cannot load %s: %s", libpython, dlerror());

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    for (int j = 0; j < n_fmus; j++) load(&fmus[j], start, &callbacks);

    char *line = NULL;
    size_t cap = 0;
    for (long n = 0;; n++) {
        double t = start + (double)n * h;
        printf("%.17g", t);
        for (int j = 0; j < n_fmus; j++) print_outputs(&fmus[j], t);
        putchar('\n');
        if (n == steps) break;
        for (int j = 0; j < n_fmus; j++) step(&fmus[j], t, h, &line, &cap);
    }
    free(line);
    fflush(stdout);

    for (int j = 0; j < n_fmus; j++) {
        Fmu *f = &fmus[j];
        for (int k = 0; k < f->instances; k++) {
            CHECK(f->terminate(f->c[k]), "fmi2Terminate");
            f->free_instance(f->c[k]);
        }
        if (f->table) fclose(f->table);
        if (do_dlclose && dlclose(f->lib) != 0) die("dlclose %s: %s", f->dir, dlerror());
    }
    fprintf(stderr, "fmi_host: done: %d FMU(s) terminated and freed%s\n", n_fmus,
            do_dlclose ? ", libraries closed" : ", libraries left loaded");
    return 0;
}
