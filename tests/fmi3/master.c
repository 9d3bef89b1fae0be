/* A small FMI 3.0 co-simulation master in plain C for the platform check of the FMI 3.0
 * FMUs (tests/python/test_fmi3_platforms.py): one source compiled for x86_64-linux (gcc),
 * aarch64-linux (aarch64-linux-gnu-gcc, run under qemu-aarch64) and x86_64-windows
 * (mingw, run under Wine) loads the unzipped FMU's binaries/<platform>/<id>.<so|dll>, so
 * the three platforms' libraries run one and the same master.
 *
 *   master FMU_DIR INPUT_CSV OUT_CSV [--stop T] [--step H] [--set NAME=VALUE ...]
 *          [--record NAME ...]
 *
 * Inputs come from an fmpy-style table (first column `time`, the others named after Float64
 * inputs), held piecewise constant: at communication point t the last row with
 * time <= t + 1e-9 applies. OUT_CSV gets `time` and the recorded Float64 variables
 * (default P_r, Q_r, v_dc) at every communication point n * H, with 17 significant digits.
 * --set takes Float64, Int32, Enumeration (an item's value) and Boolean variables. After the
 * run the master takes an FMU state at the end, serialises it, deserialises it and checks
 * that one step from each gives the same outputs bit for bit.
 *
 * Exit status: 0 when every call returned fmi3OK; 2 for bad arguments or files; 3 for an
 * FMI call that did not return fmi3OK; 4 for a restored state that stepped differently.
 */
#define __USE_MINGW_ANSI_STDIO 1 /* C99 printf ("%.17g") with mingw's msvcrt */
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define PLATFORM "x86_64-windows"
#define LIB_SUFFIX ".dll"
#else
#include <dlfcn.h>
#if defined(__aarch64__)
#define PLATFORM "aarch64-linux"
#else
#define PLATFORM "x86_64-linux"
#endif
#define LIB_SUFFIX ".so"
#endif

#include "../c/master_util.h"

/* The FMI 3.0 types this master uses (fmi3PlatformTypes.h, fmi3FunctionTypes.h). */
typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef double fmi3Float64;
typedef int32_t fmi3Int32;
typedef int64_t fmi3Int64;
typedef bool fmi3Boolean;
typedef uint8_t fmi3Byte;
typedef const char *fmi3String;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String,
                                       fmi3String);

typedef struct {
    fmi3Instance (*InstantiateCoSimulation)(fmi3String, fmi3String, fmi3String, fmi3Boolean,
                                            fmi3Boolean, fmi3Boolean, fmi3Boolean,
                                            const fmi3ValueReference *, size_t,
                                            fmi3InstanceEnvironment, fmi3LogMessageCallback,
                                            void *);
    void (*FreeInstance)(fmi3Instance);
    fmi3Status (*EnterInitializationMode)(fmi3Instance, fmi3Boolean, fmi3Float64, fmi3Float64,
                                          fmi3Boolean, fmi3Float64);
    fmi3Status (*ExitInitializationMode)(fmi3Instance);
    fmi3Status (*Terminate)(fmi3Instance);
    fmi3Status (*SetFloat64)(fmi3Instance, const fmi3ValueReference *, size_t,
                             const fmi3Float64 *, size_t);
    fmi3Status (*SetInt32)(fmi3Instance, const fmi3ValueReference *, size_t, const fmi3Int32 *,
                           size_t);
    fmi3Status (*SetInt64)(fmi3Instance, const fmi3ValueReference *, size_t, const fmi3Int64 *,
                           size_t);
    fmi3Status (*SetBoolean)(fmi3Instance, const fmi3ValueReference *, size_t,
                             const fmi3Boolean *, size_t);
    fmi3Status (*GetFloat64)(fmi3Instance, const fmi3ValueReference *, size_t, fmi3Float64 *,
                             size_t);
    fmi3Status (*DoStep)(fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Boolean *,
                         fmi3Boolean *, fmi3Boolean *, fmi3Float64 *);
    fmi3Status (*GetFMUState)(fmi3Instance, fmi3FMUState *);
    fmi3Status (*SetFMUState)(fmi3Instance, fmi3FMUState);
    fmi3Status (*FreeFMUState)(fmi3Instance, fmi3FMUState *);
    fmi3Status (*SerializedFMUStateSize)(fmi3Instance, fmi3FMUState, size_t *);
    fmi3Status (*SerializeFMUState)(fmi3Instance, fmi3FMUState, fmi3Byte *, size_t);
    fmi3Status (*DeserializeFMUState)(fmi3Instance, const fmi3Byte *, size_t, fmi3FMUState *);
} Fmi3;

static void check(fmi3Status s, const char *call) {
    if (s != fmi3OK) die(3, "%s returned status %d, not fmi3OK", call, (int)s);
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    fprintf(stderr, "[%s] (status %d): %s\n", category ? category : "", (int)status,
            message ? message : "");
}

/* The value of attribute `name` of the element starting at `start` (up to its '>'). */
static int attribute(const char *start, const char *name, char *out, size_t size) {
    const char *end = strchr(start, '>');
    size_t nl = strlen(name);
    for (const char *p = start; p && p < end; p++) {
        p = strstr(p, name);
        if (!p || p >= end) return 0;
        if ((p[-1] == ' ' || p[-1] == '\n' || p[-1] == '\t') && p[nl] == '=' && p[nl + 1] == '"') {
            const char *v = p + nl + 2, *q = strchr(v, '"');
            if (!q || q >= end || (size_t)(q - v) >= size) return 0;
            memcpy(out, v, q - v);
            out[q - v] = 0;
            return 1;
        }
    }
    return 0;
}

typedef enum { KIND_FLOAT64, KIND_INT32, KIND_ENUMERATION, KIND_BOOLEAN } Kind;
static const char *KINDS[] = {"<Float64 ", "<Int32 ", "<Enumeration ", "<Boolean "};

/* The variable `name` of modelDescription.xml: its value reference and type element. */
static fmi3ValueReference variable(const char *xml, const char *name, Kind *kind) {
    char key[160];
    snprintf(key, sizeof key, "name=\"%s\"", name);
    for (const char *p = strstr(xml, key); p; p = strstr(p + 1, key)) {
        const char *open = p;
        while (open > xml && *open != '<') open--;
        for (int k = 0; k < 4; k++) {
            if (!strncmp(open, KINDS[k], strlen(KINDS[k]))) {
                char vr[32];
                if (!attribute(open, "valueReference", vr, sizeof vr))
                    die(2, "variable %s has no valueReference", name);
                *kind = (Kind)k;
                return (fmi3ValueReference)strtoul(vr, NULL, 10);
            }
        }
    }
    die(2, "no variable '%s' in modelDescription.xml", name);
    return 0;
}

static Fmi3 load(const char *path) {
    void *lib = open_library(path);
    Fmi3 f;
#define LOAD(field) *(void **)&f.field = symbol(lib, "fmi3" #field)
    LOAD(InstantiateCoSimulation);
    LOAD(FreeInstance);
    LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode);
    LOAD(Terminate);
    LOAD(SetFloat64);
    LOAD(SetInt32);
    LOAD(SetInt64);
    LOAD(SetBoolean);
    LOAD(GetFloat64);
    LOAD(DoStep);
    LOAD(GetFMUState);
    LOAD(SetFMUState);
    LOAD(FreeFMUState);
    LOAD(SerializedFMUStateSize);
    LOAD(SerializeFMUState);
    LOAD(DeserializeFMUState);
#undef LOAD
    return f;
}

static void set_value(const Fmi3 *f, fmi3Instance c, const char *xml, const char *assignment) {
    char name[128];
    const char *eq = strchr(assignment, '=');
    if (!eq || (size_t)(eq - assignment) >= sizeof name) die(2, "--set %s: not NAME=VALUE", assignment);
    memcpy(name, assignment, eq - assignment);
    name[eq - assignment] = 0;
    const char *text = eq + 1;
    Kind kind;
    fmi3ValueReference vr = variable(xml, name, &kind);
    char *end;
    if (kind == KIND_FLOAT64) {
        double x = strtod(text, &end);
        if (*end || end == text) die(2, "--set %s: '%s' is not a number", name, text);
        check(f->SetFloat64(c, &vr, 1, &x, 1), "fmi3SetFloat64");
    } else if (kind == KIND_BOOLEAN) {
        fmi3Boolean b = !strcmp(text, "true") || !strcmp(text, "1");
        if (!b && strcmp(text, "false") && strcmp(text, "0")) die(2, "--set %s: '%s' is not a Boolean", name, text);
        check(f->SetBoolean(c, &vr, 1, &b, 1), "fmi3SetBoolean");
    } else {
        long x = strtol(text, &end, 10);
        if (*end || end == text) die(2, "--set %s: '%s' is not an integer", name, text);
        if (kind == KIND_INT32) {
            fmi3Int32 i = (fmi3Int32)x;
            check(f->SetInt32(c, &vr, 1, &i, 1), "fmi3SetInt32");
        } else {
            fmi3Int64 i = (fmi3Int64)x;
            check(f->SetInt64(c, &vr, 1, &i, 1), "fmi3SetInt64 (an Enumeration)");
        }
    }
}

static void do_step(const Fmi3 *f, fmi3Instance c, double t, double h) {
    fmi3Boolean event = true, terminate = true, early = true;
    fmi3Float64 last = -1;
    check(f->DoStep(c, t, h, true, &event, &terminate, &early, &last), "fmi3DoStep");
    if (event || terminate || early) die(3, "fmi3DoStep at %g asks for an event, a stop or returned early", t);
    if (last != t + h) die(3, "fmi3DoStep at %g: lastSuccessfulTime %.17g, not t + h", t, last);
}

int main(int argc, char **argv) {
    if (argc < 4) die(2, "usage: master FMU_DIR INPUT_CSV OUT_CSV [options] (see master.c)");
    const char *dir = argv[1], *input_csv = argv[2], *out_csv = argv[3];
    double stop = 0.7, h = 1e-4;
    const char *sets[64], *records[64];
    int n_sets = 0, n_records = 0;
    for (int i = 4; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--stop")) stop = atof(arg(argc, argv, &i));
        else if (!strcmp(a, "--step")) h = atof(arg(argc, argv, &i));
        else if (!strcmp(a, "--set") && n_sets < 64) sets[n_sets++] = arg(argc, argv, &i);
        else if (!strcmp(a, "--record") && n_records < 64) records[n_records++] = arg(argc, argv, &i);
        else die(2, "unknown or repeated-too-often argument %s", a);
    }
    if (!(h > 0) || !(stop > 0)) die(2, "--step and --stop must be positive");
    if (!n_records) {
        records[n_records++] = "P_r";
        records[n_records++] = "Q_r";
        records[n_records++] = "v_dc";
    }
    long n_steps = (long)(stop / h + 0.5);

    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path, NULL);
    char token[128], id[128];
    const char *md = strstr(xml, "<fmiModelDescription"), *cs = strstr(xml, "<CoSimulation");
    if (!md || !cs || !attribute(md, "instantiationToken", token, sizeof token) ||
        !attribute(cs, "modelIdentifier", id, sizeof id))
        die(2, "%s: no instantiationToken or no CoSimulation modelIdentifier", path);

    Table inputs = read_table(input_csv);
    fmi3ValueReference *input_vrs = malloc(inputs.columns * sizeof *input_vrs);
    for (size_t k = 1; k < inputs.columns; k++) {
        Kind kind;
        input_vrs[k - 1] = variable(xml, inputs.names[k], &kind);
        if (kind != KIND_FLOAT64) die(2, "input column %s is not a Float64 variable", inputs.names[k]);
    }
    fmi3ValueReference *record_vrs = malloc((size_t)n_records * sizeof *record_vrs);
    for (int k = 0; k < n_records; k++) {
        Kind kind;
        record_vrs[k] = variable(xml, records[k], &kind);
        if (kind != KIND_FLOAT64) die(2, "--record %s: not a Float64 variable", records[k]);
    }

    snprintf(path, sizeof path, "%s/binaries/" PLATFORM "/%s" LIB_SUFFIX, dir, id);
    Fmi3 f = load(path);
    char resources[4200];
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    fmi3Instance c = f.InstantiateCoSimulation("master", token, resources, false, false, false,
                                               false, NULL, 0, NULL, logger, NULL);
    if (!c) die(3, "fmi3InstantiateCoSimulation returned NULL");
    for (int k = 0; k < n_sets; k++) set_value(&f, c, xml, sets[k]);
    size_t n_in = inputs.columns - 1, n_rec = (size_t)n_records;
    check(f.SetFloat64(c, input_vrs, n_in, row_at(&inputs, 0.0) + 1, n_in), "fmi3SetFloat64 (inputs)");
    /* No stop time: the state check at the end steps once beyond it. */
    check(f.EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), "fmi3EnterInitializationMode");
    check(f.ExitInitializationMode(c), "fmi3ExitInitializationMode");

    double *rows = calloc((size_t)(n_steps + 2) * n_rec, sizeof(double));
    check(f.GetFloat64(c, record_vrs, n_rec, rows, n_rec), "fmi3GetFloat64");
    for (long n = 0; n < n_steps; n++) {
        double t = n * h;
        check(f.SetFloat64(c, input_vrs, n_in, row_at(&inputs, t) + 1, n_in), "fmi3SetFloat64 (inputs)");
        do_step(&f, c, t, h);
        check(f.GetFloat64(c, record_vrs, n_rec, rows + (size_t)(n + 1) * n_rec, n_rec), "fmi3GetFloat64");
    }

    /* The state at the end, kept and serialised: one more step from each, bit for bit. */
    fmi3FMUState saved = NULL, restored = NULL;
    size_t size = 0;
    double t_end = n_steps * h, *once = rows + (size_t)(n_steps + 1) * n_rec, again[64];
    check(f.GetFMUState(c, &saved), "fmi3GetFMUState");
    check(f.SerializedFMUStateSize(c, saved, &size), "fmi3SerializedFMUStateSize");
    fmi3Byte *blob = malloc(size);
    check(f.SerializeFMUState(c, saved, blob, size), "fmi3SerializeFMUState");
    do_step(&f, c, t_end, h);
    check(f.GetFloat64(c, record_vrs, n_rec, once, n_rec), "fmi3GetFloat64");
    check(f.DeserializeFMUState(c, blob, size, &restored), "fmi3DeserializeFMUState");
    for (int which = 0; which < 2; which++) {
        check(f.SetFMUState(c, which ? restored : saved), "fmi3SetFMUState");
        do_step(&f, c, t_end, h);
        check(f.GetFloat64(c, record_vrs, n_rec, again, n_rec), "fmi3GetFloat64");
        if (memcmp(again, once, n_rec * sizeof(double)))
            die(4, "the %s state stepped to other outputs", which ? "deserialised" : "saved");
    }
    check(f.FreeFMUState(c, &saved), "fmi3FreeFMUState");
    check(f.FreeFMUState(c, &restored), "fmi3FreeFMUState");
    fprintf(stderr, "master (" PLATFORM "): saved and deserialised states (%zu bytes) step alike\n", size);
    check(f.Terminate(c), "fmi3Terminate");
    f.FreeInstance(c);

    FILE *out = fopen(out_csv, "wb");
    if (!out) die(2, "cannot write %s", out_csv);
    fprintf(out, "time");
    for (int k = 0; k < n_records; k++) fprintf(out, ",%s", records[k]);
    fputc('\n', out);
    for (long n = 0; n <= n_steps; n++) {
        fprintf(out, "%.17g", n * h);
        for (size_t k = 0; k < n_rec; k++) fprintf(out, ",%.17g", rows[(size_t)n * n_rec + k]);
        fputc('\n', out);
    }
    if (fclose(out)) die(2, "cannot write %s", out_csv);
    return 0;
}
