/* A small FMI 2.0 co-simulation master in plain C, written for this check and nothing else:
 * compiled with gcc it runs an unzipped FMU's binaries/linux64/<id>.so, compiled with mingw
 * (and run under Wine) its binaries/win64/<id>.dll, so the two platforms' libraries can be
 * compared through one and the same master (tests/python/test_win64.py).
 *
 *   master FMU_DIR INPUT_CSV OUT_CSV [--stop T] [--step H] [--set NAME=VALUE ...]
 *          [--record NAME ...] [--state-at N] [--replay M] [--save-state FILE]
 *          [--restore-state FILE N] [--dump-inputs FILE]
 *
 * Inputs come from an fmpy-style table (first column `time`, the others named after input
 * variables), held piecewise constant: at communication point t the last row with
 * time <= t + 1e-9 applies. OUT_CSV gets `time` and the recorded variables (default P_r,
 * Q_r, v_dc) at every communication point n * H, printed with 17 significant digits.
 *
 * FMU state: at step N (--state-at) the master takes fmi2GetFMUstate, serialises it (and
 * writes the bytes to --save-state FILE), steps on, then restores the state twice - the
 * saved one and the one deserialised from the bytes - and replays M steps from N each
 * time, which must reproduce the recorded outputs bit for bit. --restore-state FILE N
 * starts from a serialised state instead: after initialisation it deserialises FILE, sets
 * it and steps from N * H (the rows start there).
 *
 * Exit status: 0 when every call returned fmi2OK and every replay matched; 2 for bad
 * arguments or files; 3 for an FMI call that did not return fmi2OK; 4 for a replay that
 * differed. The message on stderr names the call or the value.
 */
#define __USE_MINGW_ANSI_STDIO 1 /* C99 printf ("%.17g", "%a") with mingw's msvcrt */
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define PLATFORM "win64"
#define LIB_SUFFIX ".dll"
#else
#include <dlfcn.h>
#define PLATFORM "linux64"
#define LIB_SUFFIX ".so"
#endif

#include "../c/master_util.h"

/* The FMI 2.0 types this master uses (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Byte;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                  fmi2Real);
    fmi2Status (*EnterInitializationMode)(fmi2Component);
    fmi2Status (*ExitInitializationMode)(fmi2Component);
    fmi2Status (*Terminate)(fmi2Component);
    fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
    fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t,
                             const fmi2Integer *);
    fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference *, size_t,
                             const fmi2Boolean *);
    fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
    fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*GetFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*SetFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*FreeFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
    fmi2Status (*DeSerializeFMUstate)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);
} Fmi2;

static void check(fmi2Status s, const char *call) {
    if (s != fmi2OK) die(3, "%s returned status %d, not fmi2OK", call, (int)s);
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s] %s (status %d): ", category ? category : "", instance ? instance : "",
            (int)status);
    vfprintf(stderr, message ? message : "", ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* ---- modelDescription.xml: just enough of it (attributes of one element) ---- */

/* The value of attribute `name` inside [start, end), copied into out. */
static int attribute(const char *start, const char *end, const char *name, char *out,
                     size_t size) {
    size_t nl = strlen(name);
    for (const char *p = start; p && p < end; p++) {
        p = strstr(p, name);
        if (!p || p >= end) return 0;
        if ((p == start || p[-1] == ' ' || p[-1] == '\n' || p[-1] == '\t') && p[nl] == '=' &&
            p[nl + 1] == '"') {
            const char *v = p + nl + 2, *q = strchr(v, '"');
            if (!q || q >= end || (size_t)(q - v) >= size) return 0;
            memcpy(out, v, q - v);
            out[q - v] = 0;
            return 1;
        }
    }
    return 0;
}

typedef enum { KIND_REAL, KIND_INTEGER, KIND_BOOLEAN, KIND_OTHER } Kind;
typedef struct {
    char name[128];
    fmi2ValueReference vr;
    Kind kind;
} Variable;

static Variable *variables;
static size_t n_variables;

static void read_variables(const char *xml) {
    size_t cap = 0;
    for (const char *p = strstr(xml, "<ScalarVariable"); p; p = strstr(p + 1, "<ScalarVariable")) {
        const char *tag_end = strchr(p, '>');
        const char *end = strstr(p, "</ScalarVariable>");
        if (!tag_end) die(2, "modelDescription.xml: unterminated ScalarVariable");
        if (tag_end[-1] == '/' || !end) end = tag_end;
        if (n_variables == cap) variables = realloc(variables, (cap = cap ? 2 * cap : 256) * sizeof *variables);
        Variable *v = &variables[n_variables];
        char vr[32];
        if (!attribute(p, tag_end, "name", v->name, sizeof v->name) ||
            !attribute(p, tag_end, "valueReference", vr, sizeof vr))
            die(2, "modelDescription.xml: a ScalarVariable without name or valueReference");
        v->vr = (fmi2ValueReference)strtoul(vr, NULL, 10);
        const char *body = tag_end + 1;
        v->kind = KIND_OTHER;
        if (body < end) {
            const char *t = strchr(body, '<');
            if (t && t < end) {
                if (!strncmp(t, "<Real", 5)) v->kind = KIND_REAL;
                else if (!strncmp(t, "<Integer", 8)) v->kind = KIND_INTEGER;
                else if (!strncmp(t, "<Boolean", 8)) v->kind = KIND_BOOLEAN;
            }
        }
        n_variables++;
    }
    if (!n_variables) die(2, "modelDescription.xml lists no ScalarVariable");
}

static const Variable *variable(const char *name) {
    for (size_t i = 0; i < n_variables; i++)
        if (!strcmp(variables[i].name, name)) return &variables[i];
    die(2, "no variable '%s' in modelDescription.xml", name);
    return NULL;
}

/* ---- loading ---- */

static Fmi2 load(const char *path) {
    void *lib = open_library(path);
    Fmi2 f;
#define LOAD(field) *(void **)&f.field = symbol(lib, "fmi2" #field)
    LOAD(Instantiate);
    LOAD(FreeInstance);
    LOAD(SetupExperiment);
    LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode);
    LOAD(Terminate);
    LOAD(SetReal);
    LOAD(SetInteger);
    LOAD(SetBoolean);
    LOAD(GetReal);
    LOAD(DoStep);
    LOAD(GetFMUstate);
    LOAD(SetFMUstate);
    LOAD(FreeFMUstate);
    LOAD(SerializedFMUstateSize);
    LOAD(SerializeFMUstate);
    LOAD(DeSerializeFMUstate);
#undef LOAD
    return f;
}

static void set_value(const Fmi2 *f, fmi2Component c, const Variable *v, const char *text) {
    char *end;
    if (v->kind == KIND_REAL) {
        double x = strtod(text, &end);
        if (*end || end == text) die(2, "--set %s: '%s' is not a number", v->name, text);
        check(f->SetReal(c, &v->vr, 1, &x), "fmi2SetReal");
    } else if (v->kind == KIND_INTEGER) {
        long x = strtol(text, &end, 10);
        if (*end || end == text) die(2, "--set %s: '%s' is not an integer", v->name, text);
        fmi2Integer i = (fmi2Integer)x;
        check(f->SetInteger(c, &v->vr, 1, &i), "fmi2SetInteger");
    } else if (v->kind == KIND_BOOLEAN) {
        fmi2Boolean b;
        if (!strcmp(text, "true") || !strcmp(text, "1")) b = 1;
        else if (!strcmp(text, "false") || !strcmp(text, "0")) b = 0;
        else die(2, "--set %s: '%s' is not a Boolean", v->name, text);
        check(f->SetBoolean(c, &v->vr, 1, &b), "fmi2SetBoolean");
    } else {
        die(2, "--set %s: only Real, Integer and Boolean variables", v->name);
    }
}

/* ---- the run ---- */

typedef struct {
    const Fmi2 *f;
    fmi2Component c;
    const Table *inputs;
    fmi2ValueReference *input_vrs; /* one per table column after time */
    fmi2ValueReference *record_vrs;
    size_t n_record;
    double h;
} Run;

static void set_inputs(const Run *r, double t) {
    const double *row = row_at(r->inputs, t);
    check(r->f->SetReal(r->c, r->input_vrs, r->inputs->columns - 1, row + 1), "fmi2SetReal (inputs)");
}

/* Outputs at step n into out[n * n_record ...]. */
static void record(const Run *r, double *out) {
    check(r->f->GetReal(r->c, r->record_vrs, r->n_record, out), "fmi2GetReal");
}

/* Steps from step `from` to `to`, recording the outputs after each step into rows. */
static void step(const Run *r, long from, long to, double *rows) {
    for (long n = from; n < to; n++) {
        double t = n * r->h;
        set_inputs(r, t);
        check(r->f->DoStep(r->c, t, r->h, 1), "fmi2DoStep");
        record(r, rows + (size_t)(n + 1) * r->n_record);
    }
}

static void replay(const Run *r, fmi2FMUstate s, long from, long to, const double *rows,
                   const char *which) {
    check(r->f->SetFMUstate(r->c, s), "fmi2SetFMUstate");
    double *again = malloc(r->n_record * sizeof(double));
    for (long n = from; n < to; n++) {
        double t = n * r->h;
        set_inputs(r, t);
        check(r->f->DoStep(r->c, t, r->h, 1), "fmi2DoStep (replay)");
        record(r, again);
        for (size_t k = 0; k < r->n_record; k++) {
            double a = rows[(size_t)(n + 1) * r->n_record + k];
            if (memcmp(&again[k], &a, sizeof a))
                die(4, "%s: step %ld, output %zu is %.17g after the restore, %.17g before", which,
                    n + 1, k, again[k], a);
        }
    }
    free(again);
    fprintf(stderr, "master (" PLATFORM "): %s reproduced steps %ld..%ld bit for bit\n", which,
            from + 1, to);
}

int main(int argc, char **argv) {
    if (argc < 4) die(2, "usage: master FMU_DIR INPUT_CSV OUT_CSV [options] (see master.c)");
    const char *dir = argv[1], *input_csv = argv[2], *out_csv = argv[3];
    double stop = 0.7, h = 1e-4;
    const char *sets[64], *records[64], *save_path = NULL, *restore_path = NULL, *dump_path = NULL;
    int n_sets = 0, n_records = 0;
    long state_at = -1, replay_steps = 500, restore_at = 0;
    for (int i = 4; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--stop")) stop = atof(arg(argc, argv, &i));
        else if (!strcmp(a, "--step")) h = atof(arg(argc, argv, &i));
        else if (!strcmp(a, "--set") && n_sets < 64) sets[n_sets++] = arg(argc, argv, &i);
        else if (!strcmp(a, "--record") && n_records < 64) records[n_records++] = arg(argc, argv, &i);
        else if (!strcmp(a, "--state-at")) state_at = atol(arg(argc, argv, &i));
        else if (!strcmp(a, "--replay")) replay_steps = atol(arg(argc, argv, &i));
        else if (!strcmp(a, "--save-state")) save_path = arg(argc, argv, &i);
        else if (!strcmp(a, "--dump-inputs")) dump_path = arg(argc, argv, &i);
        else if (!strcmp(a, "--restore-state")) {
            restore_path = arg(argc, argv, &i);
            restore_at = atol(arg(argc, argv, &i));
        } else die(2, "unknown or repeated-too-often argument %s", a);
    }
    if (!(h > 0) || !(stop > 0)) die(2, "--step and --stop must be positive");
    if (!n_records) {
        records[n_records++] = "P_r";
        records[n_records++] = "Q_r";
        records[n_records++] = "v_dc";
    }
    long n_steps = (long)(stop / h + 0.5);
    if (state_at >= n_steps) die(2, "--state-at %ld is not before the last step %ld", state_at, n_steps);
    if (restore_path && (restore_at < 0 || restore_at >= n_steps))
        die(2, "--restore-state: step %ld is outside 0..%ld", restore_at, n_steps - 1);
    if (save_path && state_at < 0) die(2, "--save-state needs --state-at");

    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path, NULL);
    char guid[128], id[128];
    const char *md = strstr(xml, "<fmiModelDescription");
    const char *cs = strstr(xml, "<CoSimulation");
    if (!md || !cs || !attribute(md, strchr(md, '>'), "guid", guid, sizeof guid) ||
        !attribute(cs, strchr(cs, '>'), "modelIdentifier", id, sizeof id))
        die(2, "%s: no guid or no CoSimulation modelIdentifier", path);
    read_variables(xml);

    Table inputs = read_table(input_csv);
    if (dump_path) {
        FILE *d = fopen(dump_path, "wb");
        if (!d) die(2, "cannot write %s", dump_path);
        for (size_t k = 0; k < inputs.rows * inputs.columns; k++)
            fprintf(d, "%a%c", inputs.values[k], (k + 1) % inputs.columns ? ',' : '\n');
        fclose(d);
    }

    snprintf(path, sizeof path, "%s/binaries/" PLATFORM "/%s" LIB_SUFFIX, dir, id);
    Fmi2 f = load(path);
    char resources[4200];
    /* A file URI of the resources folder; under Windows a drive path gets its extra slash. */
    snprintf(resources, sizeof resources, "file://%s%s/resources", dir[0] == '/' ? "" : "/", dir);
    for (char *p = resources; *p; p++)
        if (*p == '\\') *p = '/';
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = f.Instantiate("master", fmi2CoSimulation, guid, resources, &callbacks, 0, 0);
    if (!c) die(3, "fmi2Instantiate returned NULL");

    Run r = {&f, c, &inputs, malloc(inputs.columns * sizeof(fmi2ValueReference)), NULL, 0, h};
    for (size_t k = 1; k < inputs.columns; k++) {
        const Variable *v = variable(inputs.names[k]);
        if (v->kind != KIND_REAL) die(2, "input column %s is not a Real variable", v->name);
        r.input_vrs[k - 1] = v->vr;
    }
    r.n_record = (size_t)n_records;
    r.record_vrs = malloc(r.n_record * sizeof(fmi2ValueReference));
    for (int k = 0; k < n_records; k++) r.record_vrs[k] = variable(records[k])->vr;

    for (int k = 0; k < n_sets; k++) {
        char name[128];
        const char *eq = strchr(sets[k], '=');
        if (!eq || (size_t)(eq - sets[k]) >= sizeof name) die(2, "--set %s: not NAME=VALUE", sets[k]);
        memcpy(name, sets[k], eq - sets[k]);
        name[eq - sets[k]] = 0;
        set_value(&f, c, variable(name), eq + 1);
    }
    set_inputs(&r, 0.0);
    check(f.SetupExperiment(c, 0, 0.0, 0.0, 1, stop), "fmi2SetupExperiment");
    check(f.EnterInitializationMode(c), "fmi2EnterInitializationMode");
    check(f.ExitInitializationMode(c), "fmi2ExitInitializationMode");

    double *rows = calloc((size_t)(n_steps + 1) * r.n_record, sizeof(double));
    long first = 0;
    if (restore_path) {
        size_t len;
        char *blob = read_file(restore_path, &len);
        fmi2FMUstate s = NULL;
        check(f.DeSerializeFMUstate(c, blob, len, &s), "fmi2DeSerializeFMUstate");
        check(f.SetFMUstate(c, s), "fmi2SetFMUstate");
        check(f.FreeFMUstate(c, &s), "fmi2FreeFMUstate");
        free(blob);
        first = restore_at;
        fprintf(stderr, "master (" PLATFORM "): restored %s (%zu bytes) at step %ld\n",
                restore_path, len, first);
    }
    record(&r, rows + (size_t)first * r.n_record);

    if (state_at >= first) {
        step(&r, first, state_at, rows);
        fmi2FMUstate saved = NULL, restored = NULL;
        size_t size = 0;
        check(f.GetFMUstate(c, &saved), "fmi2GetFMUstate");
        check(f.SerializedFMUstateSize(c, saved, &size), "fmi2SerializedFMUstateSize");
        char *blob = malloc(size);
        check(f.SerializeFMUstate(c, saved, blob, size), "fmi2SerializeFMUstate");
        if (save_path) {
            FILE *b = fopen(save_path, "wb");
            if (!b || fwrite(blob, 1, size, b) != size || fclose(b)) die(2, "cannot write %s", save_path);
        }
        step(&r, state_at, n_steps, rows);
        long until = state_at + replay_steps < n_steps ? state_at + replay_steps : n_steps;
        replay(&r, saved, state_at, until, rows, "fmi2SetFMUstate of the saved state");
        check(f.DeSerializeFMUstate(c, blob, size, &restored), "fmi2DeSerializeFMUstate");
        replay(&r, restored, state_at, until, rows, "fmi2SetFMUstate of the deserialised state");
        check(f.FreeFMUstate(c, &saved), "fmi2FreeFMUstate");
        check(f.FreeFMUstate(c, &restored), "fmi2FreeFMUstate");
        if (saved || restored) die(3, "fmi2FreeFMUstate did not set the state to NULL");
        free(blob);
    } else {
        step(&r, first, n_steps, rows);
    }
    check(f.Terminate(c), "fmi2Terminate");
    f.FreeInstance(c);

    FILE *out = fopen(out_csv, "wb"); /* "\n", not "\r\n", on Windows too */
    if (!out) die(2, "cannot write %s", out_csv);
    fprintf(out, "time");
    for (int k = 0; k < n_records; k++) fprintf(out, ",%s", records[k]);
    fputc('\n', out);
    for (long n = first; n <= n_steps; n++) {
        fprintf(out, "%.17g", n * h);
        for (size_t k = 0; k < r.n_record; k++) fprintf(out, ",%.17g", rows[(size_t)n * r.n_record + k]);
        fputc('\n', out);
    }
    if (fclose(out)) die(2, "cannot write %s", out_csv);
    return 0;
}
