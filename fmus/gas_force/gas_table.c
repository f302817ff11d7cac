/* GasForce, table mode: the gas pressure table (CSV) read when initialisation ends and
 * fitted by a periodic cubic spline per column, into the model data D that the
 * CasADi-generated output function evaluates (fmus/gas_force/model.py, layout below).
 *
 * The file rules and messages are those of cosimshaft.physics.gas_force.GasTable.from_csv
 * (and of its CSV reader): '#' lines are comments, blank lines are skipped, the first other
 * line is the header (theta_deg [deg], p_he_i / p_ce_i [Pa | kPa | bar | MPa] for
 * i = 1..GT_N_CYL, other columns read and ignored), every data cell a finite number,
 * theta strictly increasing over at most one revolution (a closing row at +360 deg equal
 * to the first), pressures > 0. Every problem names the file and its line.
 *
 * D layout: D[0] number of spline segments n, D[1] the first angle theta0 [rad],
 * D[GT_KNOTS + i] the knots [rad] (i <= n; increasing padding after them), and the
 * coefficient k (k = 0..3, p = c0 + c1 dx + c2 dx^2 + c3 dx^3, dx from the segment's left
 * knot) of column col (p_he_1..4 then p_ce_1..4) of segment i at
 * D[GT_COEF + (4 col + k) GT_MAX_ROWS + i]. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_params.h"

#define GT_N_COLS (2 * GT_N_CYL)
#define LINE_MAX_BYTES 65536
#define MAX_CELLS 256
#define DEG (3.14159265358979323846 / 180.0)

typedef struct {
    const char *file;   /* as given (for messages) */
    char *err;
    size_t n_err;
    int n_rows;
    double theta[GT_MAX_ROWS + 1];          /* deg */
    double p[GT_MAX_ROWS + 1][GT_N_COLS];    /* Pa */
    int line[GT_MAX_ROWS + 1];
    char buf[LINE_MAX_BYTES];
} Table;

static int fail(Table *t, int line, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail(Table *t, int line, const char *fmt, ...) {
    char msg[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (line > 0) snprintf(t->err, t->n_err, "parameter table_file: cannot use gas pressure table: %s, line %d: %s",
                           t->file, line, msg);
    else snprintf(t->err, t->n_err, "parameter table_file: cannot use gas pressure table: %s: %s", t->file, msg);
    return 1;
}

static char *trim(char *s) {
    char *e;
    while (isspace((unsigned char)*s)) ++s;
    e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1])) *--e = 0;
    return s;
}

static int lower_equal(const char *a, const char *b) {
    for (; *a && *b; ++a, ++b)
        if (tolower((unsigned char)*a) != *b) return 0;
    return *a == *b;
}

static int is_missing(const char *cell) {
    static const char *const tokens[] = {"", "na", "n/a", "null", "none", "-", 0};
    for (int k = 0; tokens[k]; ++k)
        if (lower_equal(cell, tokens[k])) return 1;
    return 0;
}

/* 1 when s is well-formed UTF-8 (shortest forms, no surrogates) */
static int utf8_valid(const char *s) {
    const unsigned char *p = (const unsigned char *)s;
    while (*p) {
        int n = *p < 0x80 ? 0 : (*p >> 5) == 6 ? 1 : (*p >> 4) == 14 ? 2 : (*p >> 3) == 30 ? 3 : -1;
        if (n < 0 || (n == 1 && *p < 0xC2) || (n == 3 && *p > 0xF4)) return 0;
        if (n == 2 && ((*p == 0xE0 && p[1] < 0xA0) || (*p == 0xED && p[1] >= 0xA0))) return 0;
        if (n == 3 && ((*p == 0xF0 && p[1] < 0x90) || (*p == 0xF4 && p[1] >= 0x90))) return 0;
        for (int k = 1; k <= n; ++k)
            if ((p[k] & 0xC0) != 0x80) return 0;
        p += n + 1;
    }
    return 1;
}

/* A header cell "name" or "name [unit]": 0 and name/unit (unit "" when none), else 1. */
static int header_cell(char *cell, char **name, char **unit) {
    char *p = cell, *end;
    if (!(isalpha((unsigned char)*p) || *p == '_')) return 1;
    while (isalnum((unsigned char)*p) || *p == '_') ++p;
    end = p;
    while (isspace((unsigned char)*p)) ++p;
    *unit = end; /* empty */
    if (*p == '[') {
        char *close = strchr(p, ']');
        if (!close || close[1] != 0) return 1;
        *close = 0;
        *unit = trim(p + 1);
    } else if (*p) {
        return 1;
    }
    *end = 0;
    *name = cell;
    return 0;
}

static double pressure_factor(const char *unit) {
    if (!*unit || !strcmp(unit, "Pa")) return 1.0;
    if (!strcmp(unit, "kPa")) return 1e3;
    if (!strcmp(unit, "bar")) return 1e5;
    if (!strcmp(unit, "MPa")) return 1e6;
    return 0.0;
}

/* column of the p_he_i / p_ce_i name in 0..GT_N_COLS-1, -1 for other names */
static int pressure_column(const char *name, int any_index) {
    int i, used = 0;
    char end[3];
    if (sscanf(name, "p_%2[hec]_%d%n", end, &i, &used) != 2 || name[used] != 0) return -1;
    if ((strcmp(end, "he") && strcmp(end, "ce")) || !isdigit((unsigned char)name[5])) return -1;
    if (!any_index && name[5] == '0') return -1; /* p_he_01 is no name of cylinder 1 */
    if (any_index) return i;
    if (i < 1 || i > GT_N_CYL) return -1;
    return (end[0] == 'h' ? 0 : GT_N_CYL) + i - 1;
}

static FILE *open_table(const char *path, const char *resource_dir, int *err) {
    FILE *fh = fopen(path, "rb");
    *err = errno;
    if (!fh && resource_dir && path[0] != '/' && !(path[0] && path[1] == ':')) {
        size_t n = strlen(resource_dir) + strlen(path) + 2;
        char *full = (char *)malloc(n);
        if (full) {
            snprintf(full, n, "%s/%s", resource_dir, path);
            fh = fopen(full, "rb");
            free(full);
        }
    }
    return fh;
}

/* Read the file into t (rows in file order); 0 on success. */
static int read_table(Table *t, FILE *fh) {
    char *buf = t->buf, *cells[MAX_CELLS];
    int col_of[MAX_CELLS], lineno = 0, header_line = 0, n_names = 0, theta_col = -1;
    double factor[MAX_CELLS];
    char names[MAX_CELLS][64];
    t->n_rows = 0;
    while (fgets(buf, LINE_MAX_BYTES, fh)) {
        char *line = buf, *p;
        int n_cells = 0;
        ++lineno;
        if (strlen(buf) == LINE_MAX_BYTES - 1 && buf[LINE_MAX_BYTES - 2] != '\n')
            return fail(t, lineno, "line longer than %d bytes", LINE_MAX_BYTES - 2);
        if (lineno == 1 && !strncmp(line, "\xEF\xBB\xBF", 3)) line += 3; /* UTF-8 byte order mark */
        if (!utf8_valid(line)) return fail(t, 0, "gas pressure table file is not UTF-8 text (line %d)", lineno);
        line = trim(line);
        if (*line == '#' || !*line) continue;
        for (p = line;; ++p) { /* split at commas */
            char *comma = strchr(p, ',');
            if (n_cells == MAX_CELLS) return fail(t, lineno, "more than %d columns", MAX_CELLS);
            cells[n_cells++] = p;
            if (!comma) break;
            *comma = 0;
            p = comma;
        }
        for (int k = 0; k < n_cells; ++k) cells[k] = trim(cells[k]);
        if (!header_line) {
            header_line = lineno;
            for (int k = 0; k < n_cells; ++k) {
                char *name, *unit, cell[256];
                snprintf(cell, sizeof cell, "%s", cells[k]);
                if (header_cell(cells[k], &name, &unit) || strlen(name) >= sizeof names[0])
                    return fail(t, lineno, "header cell '%s' is not a column name (optionally followed by [unit])", cell);
                for (int q = 0; q < k; ++q)
                    if (!strcmp(names[q], name)) return fail(t, lineno, "column '%s' appears twice", name);
                snprintf(names[k], sizeof names[k], "%s", name);
                col_of[k] = -1;
                factor[k] = 1.0;
                if (!strcmp(name, "theta_deg")) {
                    if (*unit && strcmp(unit, "deg"))
                        return fail(t, lineno, "unit [%s] of column 'theta_deg' is not one of deg", unit);
                    theta_col = k;
                } else if (pressure_column(name, 1) >= 0) {
                    factor[k] = pressure_factor(unit);
                    if (factor[k] == 0.0)
                        return fail(t, lineno, "unit [%s] of column '%s' is not one of Pa, kPa, bar, MPa", unit, name);
                    col_of[k] = pressure_column(name, 0);
                }
            }
            n_names = n_cells;
            if (theta_col < 0) {
                char found[512] = "";
                for (int k = 0; k < n_names; ++k) {
                    strncat(found, k ? ", " : "", sizeof found - strlen(found) - 1);
                    strncat(found, names[k], sizeof found - strlen(found) - 1);
                }
                for (int k = 0; k < n_names; ++k)
                    if (lower_equal(names[k], "theta_deg"))
                        return fail(t, lineno, "header lacks the required column(s) theta_deg (found %s); names "
                                    "are case-sensitive: '%s' for 'theta_deg'", found, names[k]);
                return fail(t, lineno, "header lacks the required column(s) theta_deg (found %s)", found);
            }
            continue;
        }
        if (n_cells < n_names)
            return fail(t, lineno, "too few columns (%d; the header has %d)", n_cells, n_names);
        if (n_cells > n_names)
            return fail(t, lineno, "too many columns (%d; the header has %d)", n_cells, n_names);
        if (t->n_rows == GT_MAX_ROWS)
            return fail(t, lineno, "more than %d data rows (the FMU's table limit; resample the table)", GT_MAX_ROWS);
        for (int k = 0; k < n_cells; ++k) {
            char *end;
            double v;
            if (is_missing(cells[k])) {
                if (!*cells[k]) return fail(t, lineno, "missing value (empty cell) in column '%s'", names[k]);
                return fail(t, lineno, "missing value '%s' in column '%s'", cells[k], names[k]);
            }
            v = strtod(cells[k], &end);
            if (end == cells[k] || *end || strpbrk(cells[k], "xX")) /* decimal only, as Python's float */
                return fail(t, lineno, "non-numeric cell '%s' in column '%s'", cells[k], names[k]);
            if (!isfinite(v)) return fail(t, lineno, "cell '%s' in column '%s' is not finite", cells[k], names[k]);
            if (k == theta_col) t->theta[t->n_rows] = v;
            else if (col_of[k] >= 0) t->p[t->n_rows][col_of[k]] = v * factor[k];
        }
        t->line[t->n_rows++] = lineno;
    }
    if (ferror(fh)) return fail(t, 0, "cannot read gas pressure table file (read error)");
    if (!header_line) return fail(t, lineno, "no header line (file has no data)");
    for (int i = 1; i <= GT_N_CYL; ++i)
        for (int e = 0; e < 2; ++e) {
            int found = 0;
            for (int k = 0; k < n_names; ++k) found |= col_of[k] == e * GT_N_CYL + i - 1;
            if (!found)
                return fail(t, header_line, "column p_%s_%d is missing (%d cylinder(s) expected)",
                            e ? "ce" : "he", i, GT_N_CYL);
        }
    if (t->n_rows < 3)
        return fail(t, t->n_rows ? t->line[t->n_rows - 1] : header_line,
                    "%d data row(s); a periodic spline needs at least 3", t->n_rows);
    return 0;
}

/* The rules on the values (GasTable.from_csv's order); closes the revolution. */
static int check_and_close(Table *t) {
    int n = t->n_rows;
    double *th = t->theta;
    for (int r = 1; r < n; ++r)
        if (!(th[r] > th[r - 1]))
            return fail(t, t->line[r], "theta_deg %g is not greater than the previous %g", th[r], th[r - 1]);
    for (int r = 0; r < n; ++r)
        if (th[r] - th[0] > 360.0 * (1 + 1e-9))
            return fail(t, t->line[r], "theta_deg %g lies more than 360 deg after the first row", th[r]);
    for (int e = 0; e < 2; ++e)
        for (int r = 0; r < n; ++r)
            for (int i = 0; i < GT_N_CYL; ++i) {
                double v = t->p[r][e * GT_N_CYL + i];
                if (!(v > 0))
                    return fail(t, t->line[r], "p_%s_%d = %g Pa is not a positive absolute pressure",
                                e ? "ce" : "he", i + 1, v);
            }
    if (fabs((th[n - 1] - th[0]) - 360.0) <= 1e-9 * 360.0) {
        double scale = 1.0;
        for (int r = 0; r < n; ++r)
            for (int c = 0; c < GT_N_COLS; ++c) scale = fmax(scale, fabs(t->p[r][c]));
        for (int c = 0; c < GT_N_COLS; ++c)
            if (!(fabs(t->p[n - 1][c] - t->p[0][c]) <= 1e-12 * scale + 1e-9 * fabs(t->p[0][c])))
                return fail(t, t->line[n - 1], "the closing row at 360 deg after the first differs from the "
                            "first row (the table must be periodic)");
        th[n - 1] = th[0] + 360.0;
        memcpy(t->p[n - 1], t->p[0], sizeof t->p[0]);
    } else {
        th[n] = th[0] + 360.0;
        memcpy(t->p[n], t->p[0], sizeof t->p[0]);
        t->n_rows = ++n;
    }
    if (n < 4) {
        snprintf(t->err, t->n_err, "parameter table_file: cannot use gas pressure table: %s: a periodic spline "
                 "needs at least 3 distinct angles", t->file);
        return 1;
    }
    return 0;
}

/* Periodic cubic spline through (x[0..n], y[0..n]), y[n] = y[0]: the second derivatives
 * M[0..n-1] from the cyclic tridiagonal system
 *   h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = 6 (d[i] - d[i-1]),
 * d[i] = (y[i+1] - y[i]) / h[i], indices mod n, solved by the Thomas algorithm with the
 * Sherman-Morrison correction for the two corner entries; then the coefficients of each
 * segment into c0..c3 (stride GT_MAX_ROWS). Work arrays w of 5 n doubles. */
static void periodic_spline(int n, const double *x, const double *y, double *c0, double *c1,
                            double *c2, double *c3, double *w) {
    double *h = w, *a = w + n, *b = w + 2 * n, *r = w + 3 * n, *z = w + 4 * n;
    double gamma, fact, M_i, M_j;
    for (int i = 0; i < n; ++i) h[i] = x[i + 1] - x[i];
    /* A = tridiag(h[i-1], 2 (h[i-1] + h[i]), h[i]) with corners A[0][n-1] = h[n-1],
     * A[n-1][0] = h[n-1]; A = B + u v^T, u = (gamma, 0.., h[n-1]), v = (1, 0.., h[n-1]/gamma) */
    gamma = -2.0 * (h[n - 1] + h[0]);
    for (int i = 0; i < n; ++i) {
        int im = (i + n - 1) % n;
        b[i] = 2.0 * (h[im] + h[i]);
        r[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i == 0 ? n - 1 : i - 1]) / h[im]);
        a[i] = h[im]; /* sub-diagonal of row i */
        z[i] = 0.0;
    }
    b[0] -= gamma;
    b[n - 1] -= h[n - 1] * h[n - 1] / gamma;
    z[0] = gamma;
    z[n - 1] = h[n - 1];
    /* forward sweep on both right-hand sides (super-diagonal of row i is h[i]) */
    for (int i = 1; i < n; ++i) {
        double m = a[i] / b[i - 1];
        b[i] -= m * h[i - 1];
        r[i] -= m * r[i - 1];
        z[i] -= m * z[i - 1];
    }
    r[n - 1] /= b[n - 1];
    z[n - 1] /= b[n - 1];
    for (int i = n - 2; i >= 0; --i) {
        r[i] = (r[i] - h[i] * r[i + 1]) / b[i];
        z[i] = (z[i] - h[i] * z[i + 1]) / b[i];
    }
    fact = (r[0] + h[n - 1] * r[n - 1] / gamma) / (1.0 + z[0] + h[n - 1] * z[n - 1] / gamma);
    for (int i = 0; i < n; ++i) r[i] -= fact * z[i]; /* r = M */
    for (int i = 0; i < n; ++i) {
        M_i = r[i];
        M_j = r[(i + 1) % n];
        c0[i] = y[i];
        c1[i] = (y[i + 1] - y[i]) / h[i] - h[i] * (2.0 * M_i + M_j) / 6.0;
        c2[i] = 0.5 * M_i;
        c3[i] = (M_j - M_i) / (6.0 * h[i]);
    }
}

int GasForce_load_table(const double *P, const char *const *strings, const char *resource_dir,
                        double *D, char *err, size_t n_err) {
    Table *t;
    FILE *fh;
    int open_errno, rc, n;
    double *x, *y, *w;
    if (P[P_mode] != GT_MODE_TABLE) return 0; /* indicator mode: no data */
    if (!strings[S_table_file][0]) {
        snprintf(err, n_err, "parameter table_file: table mode needs a gas pressure table file");
        return 1;
    }
    t = (Table *)calloc(1, sizeof(Table));
    x = (double *)malloc(sizeof(double) * 7 * (GT_MAX_ROWS + 1));
    if (!t || !x) {
        free(t); free(x);
        snprintf(err, n_err, "parameter table_file: out of memory");
        return 1;
    }
    y = x + (GT_MAX_ROWS + 1);
    w = y + (GT_MAX_ROWS + 1);
    t->file = strings[S_table_file];
    t->err = err;
    t->n_err = n_err;
    fh = open_table(t->file, resource_dir, &open_errno);
    if (!fh) {
        rc = fail(t, 0, "cannot read gas pressure table file (%s)", strerror(open_errno));
    } else {
        rc = read_table(t, fh);
        fclose(fh);
    }
    if (!rc) rc = check_and_close(t);
    if (!rc) {
        n = t->n_rows - 1; /* segments */
        D[0] = n;
        D[1] = t->theta[0] * DEG;
        for (int i = 0; i <= GT_MAX_ROWS; ++i)
            D[GT_KNOTS + i] = i <= n ? t->theta[i] * DEG : t->theta[n] * DEG + (i - n);
        for (int i = 0; i <= n; ++i) x[i] = t->theta[i] * DEG;
        for (int col = 0; col < GT_N_COLS; ++col) {
            double *c = D + GT_COEF + 4 * col * GT_MAX_ROWS;
            for (int i = 0; i <= n; ++i) y[i] = t->p[i][col];
            periodic_spline(n, x, y, c, c + GT_MAX_ROWS, c + 2 * GT_MAX_ROWS, c + 3 * GT_MAX_ROWS, w);
        }
    }
    free(t);
    free(x);
    return rc;
}
