/* What the C test masters share (tests/win64/master.c for FMI 2.0 on linux64 and win64,
 * tests/fmi3/master.c for FMI 3.0 on three platforms): fatal errors with the platform's
 * name, reading a file, the fmpy-style input table, the library and its symbols, the
 * command line's values. Static functions in a header: each master is one translation
 * unit, compiled by its test without a build system.
 *
 * The including file defines PLATFORM (its name for the platform, in messages) and
 * includes <windows.h> (_WIN32) or <dlfcn.h> first, as well as <stdarg.h>, <stdio.h>,
 * <stdlib.h> and <string.h>.
 */
#ifndef HPFC_MASTER_UTIL_H
#define HPFC_MASTER_UTIL_H

/* Exit with `code` after a line on stderr that names the platform. */
static void die(int code, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "master (" PLATFORM "): ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(code);
}

/* The whole file, NUL-terminated; its length in *len unless len is NULL. */
static char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) die(2, "cannot open %s", path);
    size_t cap = 1 << 16, n = 0, got;
    char *buf = malloc(cap + 1);
    while (buf && (got = fread(buf + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) buf = realloc(buf, (cap *= 2) + 1);
    }
    fclose(f);
    if (!buf) die(2, "out of memory reading %s", path);
    buf[n] = 0;
    if (len) *len = n;
    return buf;
}

/* An fmpy-style input table: the first column `time`, then one column per input. */
typedef struct {
    size_t columns, rows; /* columns counts `time` */
    char (*names)[128];
    double *values; /* rows x columns */
} Table;

static Table read_table(const char *path) {
    char *text = read_file(path, NULL);
    Table t = {0};
    char *line = strtok(text, "\r\n");
    if (!line) die(2, "%s is empty", path);
    for (char *p = line; p; p = strchr(p, ',')) {
        if (*p == ',') p++;
        t.columns++;
        t.names = realloc(t.names, t.columns * sizeof *t.names);
        size_t k = strcspn(p, ",");
        if (k >= sizeof t.names[0]) die(2, "%s: a column name is too long", path);
        memcpy(t.names[t.columns - 1], p, k);
        t.names[t.columns - 1][k] = 0;
    }
    if (strcmp(t.names[0], "time")) die(2, "%s: the first column is '%s', not time", path, t.names[0]);
    size_t cap = 0;
    while ((line = strtok(NULL, "\r\n"))) {
        if (t.rows == cap) t.values = realloc(t.values, (cap = cap ? 2 * cap : 64) * t.columns * sizeof(double));
        char *p = line;
        for (size_t c = 0; c < t.columns; c++) {
            char *end;
            t.values[t.rows * t.columns + c] = strtod(p, &end);
            if (end == p || (c + 1 < t.columns && *end != ',') || (c + 1 == t.columns && *end))
                die(2, "%s: row %zu, column %zu is not a number", path, t.rows + 1, c + 1);
            p = end + 1;
        }
        if (t.rows && t.values[t.rows * t.columns] < t.values[(t.rows - 1) * t.columns])
            die(2, "%s: time goes backwards at row %zu", path, t.rows + 1);
        t.rows++;
    }
    if (!t.rows) die(2, "%s has no rows", path);
    return t;
}

/* The row that holds at `time`: the last one with time <= time + 1e-9. */
static const double *row_at(const Table *t, double time) {
    size_t r = 0;
    while (r + 1 < t->rows && t->values[(r + 1) * t->columns] <= time + 1e-9) r++;
    return &t->values[r * t->columns];
}

/* The shared library at `path`, loaded. */
static void *open_library(const char *path) {
#ifdef _WIN32
    void *lib = (void *)LoadLibraryA(path);
    if (!lib) die(2, "LoadLibrary(%s) failed: error %lu", path, (unsigned long)GetLastError());
#else
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) die(2, "dlopen(%s) failed: %s", path, dlerror());
#endif
    return lib;
}

static void *symbol(void *lib, const char *name) {
#ifdef _WIN32
    void *f = (void *)GetProcAddress((HMODULE)lib, name);
#else
    void *f = dlsym(lib, name);
#endif
    if (!f) die(2, "the library does not export %s", name);
    return f;
}

/* The value after option argv[*i], which it steps over. */
static const char *arg(int argc, char **argv, int *i) {
    if (*i + 1 >= argc) die(2, "%s needs a value", argv[*i]);
    return argv[++*i];
}

#endif
