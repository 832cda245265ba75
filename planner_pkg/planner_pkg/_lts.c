/* Optional compiled kernel of planner_pkg.lazy_theta_star: flat Lazy Theta* on a padded,
 * flattened voxel grid (the SearchGrid layout).
 *
 * The same algorithm, step for step, as the pure-Python reference
 * lazy_theta_star._lazy_theta_star_python: the same heap order (f, -g, node), the same move
 * order and costs (passed in from SearchGrid.moves, so they have one definition), the same
 * lazy parent check with the walk of _los_walk.h, the same expansion cap and the same float
 * arithmetic; so it returns the same path, cost and counts (tests compare the two).  It is
 * ~100x faster per expansion: HLT*'s budgeted passage checks on Warframe Complex are its tail
 * (planner_pkg/README.md).  The GIL is released while it searches.
 *
 * search(blk, sx, sy, moves, start, goal, weight, max_expansions, time_limit)
 *   -> (status, path, cost, expansions, los_checks)
 *   blk: bytes, one byte per padded cell, nonzero = blocked;  sx, sy: flat strides;  moves:
 *   26 tuples (flat offset, cost, dx, dy, dz) in SearchGrid.MOVES order (faces, edges,
 *   corners);  start, goal: flat nodes;  max_expansions < 0: no cap;  time_limit < 0: none (s).
 *   status: 'found' | 'no_path' | 'capped' | 'timeout';  path: list of flat nodes or None.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <limits.h>
#include <time.h>

#include "_los_walk.h"

#define EMPTY LLONG_MIN
#define NO_PARENT (-3)

typedef struct {
    long long key; /* node, EMPTY = empty slot */
    long long parent;
    double g;
    int closed;
} Entry;

typedef struct {
    Entry *e;
    size_t mask; /* capacity - 1 (capacity a power of two) */
    size_t used;
} Table;

typedef struct {
    double f, neg_g;
    long long n;
} Item;

typedef struct {
    Item *a;
    size_t n, cap;
} Heap;

static size_t slot_of(long long key, size_t mask) {
    return (size_t)(((unsigned long long)key * 0x9E3779B97F4A7C15ULL) >> 17) & mask;
}

static int table_init(Table *t, size_t cap) {
    t->e = malloc(cap * sizeof(Entry));
    if (!t->e) return -1;
    for (size_t i = 0; i < cap; i++) t->e[i].key = EMPTY;
    t->mask = cap - 1;
    t->used = 0;
    return 0;
}

/* the entry of key, or NULL if absent */
static Entry *table_find(const Table *t, long long key) {
    for (size_t i = slot_of(key, t->mask);; i = (i + 1) & t->mask) {
        if (t->e[i].key == key) return &t->e[i];
        if (t->e[i].key == EMPTY) return NULL;
    }
}

static int table_grow(Table *t) {
    Table n;
    if (table_init(&n, 2 * (t->mask + 1))) return -1;
    for (size_t i = 0; i <= t->mask; i++) {
        if (t->e[i].key == EMPTY) continue;
        size_t j = slot_of(t->e[i].key, n.mask);
        while (n.e[j].key != EMPTY) j = (j + 1) & n.mask;
        n.e[j] = t->e[i];
    }
    n.used = t->used;
    free(t->e);
    *t = n;
    return 0;
}

/* the entry of key, inserted (g = inf, not closed) if absent; NULL when out of memory */
static Entry *table_get(Table *t, long long key) {
    if (2 * (t->used + 1) > t->mask + 1 && table_grow(t)) return NULL;
    size_t i = slot_of(key, t->mask);
    for (; t->e[i].key != EMPTY; i = (i + 1) & t->mask)
        if (t->e[i].key == key) return &t->e[i];
    t->e[i].key = key;
    t->e[i].parent = NO_PARENT;
    t->e[i].g = INFINITY;
    t->e[i].closed = 0;
    t->used++;
    return &t->e[i];
}

/* Python's tuple order of (f, -g, node) */
static int less(const Item *a, const Item *b) {
    if (a->f != b->f) return a->f < b->f;
    if (a->neg_g != b->neg_g) return a->neg_g < b->neg_g;
    return a->n < b->n;
}

static int heap_push(Heap *h, Item it) {
    if (h->n == h->cap) {
        size_t cap = h->cap ? 2 * h->cap : 1024;
        Item *a = realloc(h->a, cap * sizeof(Item));
        if (!a) return -1;
        h->a = a;
        h->cap = cap;
    }
    size_t i = h->n++;
    while (i > 0) {
        size_t p = (i - 1) / 2;
        if (!less(&it, &h->a[p])) break;
        h->a[i] = h->a[p];
        i = p;
    }
    h->a[i] = it;
    return 0;
}

static Item heap_pop(Heap *h) {
    Item top = h->a[0], last = h->a[--h->n];
    size_t i = 0;
    for (;;) {
        size_t c = 2 * i + 1;
        if (c >= h->n) break;
        if (c + 1 < h->n && less(&h->a[c + 1], &h->a[c])) c++;
        if (!less(&h->a[c], &last)) break;
        h->a[i] = h->a[c];
        i = c;
    }
    if (h->n) h->a[i] = last;
    return top;
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

enum { FOUND, NO_PATH, CAPPED, TIMEOUT, NOMEM };

typedef struct {
    const unsigned char *blk;
    long long sx, sy, start, goal, cap;
    double w, deadline; /* deadline < 0: none */
    long long off[26], dx[26], dy[26], dz[26];
    double cost[26];
    int sub[26][3], nsub[26]; /* the moves a move sweeps past (no corner cutting) */
    long long expansions, los_checks;
} Search;

/* allowed[i]: move i from free node s keeps every cell it sweeps past free (faces first,
 * then edges from their faces, corners from their edges: the order of MOVES) */
static void allowed(const Search *q, long long s, int *ok) {
    for (int i = 0; i < 26; i++) {
        int a = !q->blk[s + q->off[i]];
        for (int k = 0; a && k < q->nsub[i]; k++) a = ok[q->sub[i][k]];
        ok[i] = a;
    }
}

static int run(Search *q, Table *t, Heap *h) {
    const long long sx = q->sx, sy = q->sy, goal = q->goal;
    const long long gx = goal / sx, gy = goal % sx / sy, gz = goal % sx % sy;
    const double w = q->w;
    Entry *e = table_get(t, q->start);
    if (!e) return NOMEM;
    e->g = 0.0;
    e->parent = q->start;
    {
        long long x = q->start / sx, y = q->start % sx / sy, z = q->start % sx % sy;
        Item it = {w * sqrt((double)((x - gx) * (x - gx) + (y - gy) * (y - gy) +
                                     (z - gz) * (z - gz))),
                   0.0, q->start};
        if (heap_push(h, it)) return NOMEM;
    }
    int ok[26];
    while (h->n) {
        const long long s = heap_pop(h).n;
        Entry *es = table_find(t, s);
        if (es->closed) continue;
        const long long x = s / sx, y = s % sx / sy, z = s % sx % sy;
        allowed(q, s, ok);
        long long p = es->parent;
        if (p != s) { /* SetVertex: verify the lazily assumed parent */
            q->los_checks++;
            if (!los_walk(q->blk, sx, sy, x, y, z, p / sx, p % sx / sy, p % sx % sy)) {
                double best = INFINITY;
                for (int i = 0; i < 26; i++) {
                    if (!ok[i]) continue;
                    const Entry *en = table_find(t, s + q->off[i]);
                    if (en && en->closed) {
                        const double v = en->g + q->cost[i];
                        if (v < best) {
                            best = v;
                            p = s + q->off[i];
                        }
                    }
                }
                es->g = best;
                es->parent = p;
            }
        }
        if (s == goal) return FOUND;
        es->closed = 1;
        q->expansions++;
        if (q->cap >= 0 && q->expansions > q->cap) return CAPPED;
        if (q->deadline >= 0 && !(q->expansions & 1023) && now_s() > q->deadline) return TIMEOUT;
        /* path 2 from parent(s) for every neighbour (lazy: no line of sight yet) */
        const long long px = p / sx, py = p % sx / sy, pz = p % sx % sy;
        const double gp = table_find(t, p)->g;
        for (int i = 0; i < 26; i++) {
            if (!ok[i]) continue;
            const long long n = s + q->off[i];
            Entry *en = table_find(t, n);
            if (en && (en->parent == p || en->closed)) continue;
            const long long nx = x + q->dx[i], ny = y + q->dy[i], nz = z + q->dz[i];
            const double ng = gp + sqrt((double)((nx - px) * (nx - px) + (ny - py) * (ny - py) +
                                                 (nz - pz) * (nz - pz)));
            if (ng < (en ? en->g : INFINITY)) {
                if (!en && !(en = table_get(t, n))) return NOMEM;
                en->g = ng;
                en->parent = p;
                Item it = {ng + w * sqrt((double)((nx - gx) * (nx - gx) + (ny - gy) * (ny - gy) +
                                                  (nz - gz) * (nz - gz))),
                           -ng, n};
                if (heap_push(h, it)) return NOMEM;
            }
        }
    }
    return NO_PATH;
}

static int parse_moves(PyObject *moves, Search *q) {
    PyObject *seq = PySequence_Fast(moves, "moves must be a sequence");
    if (!seq) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != 26) {
        Py_DECREF(seq);
        PyErr_SetString(PyExc_ValueError, "moves must hold the 26 neighbour moves");
        return -1;
    }
    for (int i = 0; i < 26; i++) {
        PyObject *m = PySequence_Fast_GET_ITEM(seq, i);
        if (!PyArg_ParseTuple(m, "LdLLL", &q->off[i], &q->cost[i], &q->dx[i], &q->dy[i],
                              &q->dz[i])) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    /* the moves each move sweeps past: the moves with one of its nonzero components dropped */
    for (int i = 0; i < 26; i++) {
        long long d[3] = {q->dx[i], q->dy[i], q->dz[i]};
        int nz = (d[0] != 0) + (d[1] != 0) + (d[2] != 0);
        q->nsub[i] = 0;
        if (nz < 2) continue;
        for (int c = 0; c < 3; c++) {
            if (!d[c]) continue;
            long long e[3] = {d[0], d[1], d[2]};
            e[c] = 0;
            int j = 0;
            while (j < i && !(q->dx[j] == e[0] && q->dy[j] == e[1] && q->dz[j] == e[2])) j++;
            if (j == i) {
                PyErr_SetString(PyExc_ValueError, "moves must list faces, then edges, then corners");
                return -1;
            }
            q->sub[i][q->nsub[i]++] = j;
        }
    }
    return 0;
}

/* The Python result (status, nodes, cost, expansions, los_checks) of a search that ended with
 * `status`: when FOUND, the nodes of the parent chain from `from` back to `stop` (`stop` itself
 * when `with_stop`), in path order, and `cost`; NULL (an exception set) on error. */
static PyObject *result(int status, const Table *t, long long from, long long stop, int with_stop,
                        double cost, long long expansions, long long los_checks) {
    if (status == NOMEM) return PyErr_NoMemory();
    if (status != FOUND) {
        const char *name = status == CAPPED ? "capped" : status == TIMEOUT ? "timeout" : "no_path";
        return Py_BuildValue("(sOdLL)", name, Py_None, INFINITY, expansions, los_checks);
    }
    PyObject *nodes = PyList_New(0), *res = NULL;
    int fail = !nodes;
    for (long long n = from; !fail; n = table_find(t, n)->parent) {
        if (n == stop && !with_stop) break;
        PyObject *v = PyLong_FromLongLong(n);
        fail = !v || PyList_Append(nodes, v);
        Py_XDECREF(v);
        if (n == stop) break;
    }
    if (!fail && !PyList_Reverse(nodes))
        res = Py_BuildValue("(sOdLL)", "found", nodes, cost, expansions, los_checks);
    Py_XDECREF(nodes);
    return res;
}

static PyObject *lts_search(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *blk_obj, *moves;
    Search q;
    double time_limit;
    if (!PyArg_ParseTuple(args, "SLLOLLdLd", &blk_obj, &q.sx, &q.sy, &moves, &q.start, &q.goal,
                          &q.w, &q.cap, &time_limit))
        return NULL;
    const long long size = (long long)PyBytes_GET_SIZE(blk_obj);
    if (q.sx <= 0 || q.sy <= 0 || q.start < 0 || q.goal < 0 || q.start >= size ||
        q.goal >= size) {
        PyErr_SetString(PyExc_IndexError, "start or goal outside the grid");
        return NULL;
    }
    if (parse_moves(moves, &q)) return NULL;
    q.blk = (const unsigned char *)PyBytes_AS_STRING(blk_obj);
    q.expansions = q.los_checks = 0;
    if (q.blk[q.start] || q.blk[q.goal])
        return Py_BuildValue("(sOdLL)", "no_path", Py_None, INFINITY, 0LL, 0LL);
    Table t;
    Heap h = {NULL, 0, 0};
    if (table_init(&t, 1 << 12)) return PyErr_NoMemory();
    int status;
    Py_BEGIN_ALLOW_THREADS
    q.deadline = time_limit < 0 ? -1.0 : now_s() + time_limit;
    status = run(&q, &t, &h);
    Py_END_ALLOW_THREADS
    free(h.a);
    PyObject *res = result(status, &t, q.goal, q.start, 1,
                           status == FOUND ? table_find(&t, q.goal)->g : INFINITY, q.expansions,
                           q.los_checks);
    free(t.e);
    return res;
}

/* ---- Lazy Theta* on one HLT* lattice level (lattice_search.lattice_lazy_theta_star) ---- */

#define START (-1)
#define GOAL (-2)
#define MAX_LINKS 64

typedef struct {
    const unsigned char *blk; /* the fine grid (line of sight) */
    long long fsx, fsy;
    const uint32_t *mask; /* per lattice node: bit i set iff move i is allowed */
    long long nmask, lsx, lsy, K, cap;
    long long s[3], g[3]; /* fine start and goal cells (unpadded) */
    double w, deadline;
    long long off[26], dx[26], dy[26], dz[26]; /* lattice moves in fine cells */
    double cost[26];
    long long sl[MAX_LINKS], gl[MAX_LINKS]; /* the virtual links: lattice node, distance */
    double sld[MAX_LINKS], gld[MAX_LINKS];
    int nsl, ngl;
    long long expansions, los_checks;
} Lattice;

static void fine_of(const Lattice *q, long long n, long long *c) {
    c[0] = (n / q->lsx - 1) * q->K;
    c[1] = (n % q->lsx / q->lsy - 1) * q->K;
    c[2] = (n % q->lsx % q->lsy - 1) * q->K;
}

/* the fine cell of node u (START, GOAL or a lattice node) */
static void cell_of(const Lattice *q, long long u, long long *c) {
    if (u == START || u == GOAL) {
        const long long *v = u == START ? q->s : q->g;
        c[0] = v[0], c[1] = v[1], c[2] = v[2];
    } else {
        fine_of(q, u, c);
    }
}

static int fine_visible(const Lattice *q, const long long *a, const long long *b) {
    return los_walk(q->blk, q->fsx, q->fsy, a[0] + 1, a[1] + 1, a[2] + 1, b[0] + 1, b[1] + 1,
                    b[2] + 1);
}

static int link_of(const long long *nodes, int n, long long u) {
    for (int i = 0; i < n; i++)
        if (nodes[i] == u) return i;
    return -1;
}

static double dist3(const long long *a, const long long *b) {
    return sqrt((double)((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                         (a[2] - b[2]) * (a[2] - b[2])));
}

static int run_lattice(Lattice *q, Table *t, Heap *h) {
    const double w = q->w;
    Entry *e = table_get(t, START);
    if (!e) return NOMEM;
    e->g = 0.0;
    e->parent = START;
    e->closed = 1;
    for (int i = 0; i < q->nsl; i++) {
        long long f[3];
        if (!(e = table_get(t, q->sl[i]))) return NOMEM;
        e->g = q->sld[i];
        e->parent = START;
        fine_of(q, q->sl[i], f);
        Item it = {q->sld[i] + w * dist3(f, q->g), -q->sld[i], q->sl[i]};
        if (heap_push(h, it)) return NOMEM;
    }
    uint32_t ok = 0;
    while (h->n) {
        const long long u = heap_pop(h).n;
        Entry *eu = table_find(t, u);
        if (eu->closed) continue;
        long long c[3], pc[3];
        cell_of(q, u, c);
        if (u != GOAL) ok = q->mask[u];
        long long p = eu->parent;
        cell_of(q, p, pc);
        if (p != START || link_of(q->sl, q->nsl, u) < 0) {
            /* SetVertex: verify the lazily assumed parent on the fine grid */
            q->los_checks++;
            if (!fine_visible(q, c, pc)) {
                double best = INFINITY;
                if (u == GOAL) {
                    for (int i = 0; i < q->ngl; i++) {
                        const Entry *en = table_find(t, q->gl[i]);
                        if (en && en->closed && en->g + q->gld[i] < best) {
                            best = en->g + q->gld[i];
                            p = q->gl[i];
                        }
                    }
                } else {
                    for (int i = 0; i < 26; i++) {
                        if (!(ok >> i & 1)) continue;
                        const Entry *en = table_find(t, u + q->off[i]);
                        if (en && en->closed && en->g + q->cost[i] < best) {
                            best = en->g + q->cost[i];
                            p = u + q->off[i];
                        }
                    }
                    const int k = link_of(q->sl, q->nsl, u);
                    if (k >= 0 && q->sld[k] < best) {
                        best = q->sld[k];
                        p = START;
                    }
                }
                eu->g = best;
                eu->parent = p;
                cell_of(q, p, pc);
            }
        }
        if (u == GOAL) return FOUND;
        eu->closed = 1;
        q->expansions++;
        if (q->cap >= 0 && q->expansions > q->cap) return CAPPED;
        if (q->deadline >= 0 && !(q->expansions & 255) && now_s() > q->deadline) return TIMEOUT;
        const double gp = table_find(t, p)->g;
        for (int i = 0; i < 26; i++) {
            if (!(ok >> i & 1)) continue;
            const long long n = u + q->off[i];
            Entry *en = table_find(t, n);
            if (en && (en->parent == p || en->closed)) continue;
            const long long nc[3] = {c[0] + q->dx[i], c[1] + q->dy[i], c[2] + q->dz[i]};
            const double ng = gp + dist3(nc, pc);
            if (ng < (en ? en->g : INFINITY)) {
                if (!en && !(en = table_get(t, n))) return NOMEM;
                en->g = ng;
                en->parent = p;
                Item it = {ng + w * dist3(nc, q->g), -ng, n};
                if (heap_push(h, it)) return NOMEM;
            }
        }
        if (link_of(q->gl, q->ngl, u) >= 0) {
            const double ng = gp + dist3(q->g, pc);
            Entry *eg = table_find(t, GOAL);
            if (ng < (eg ? eg->g : INFINITY)) {
                if (!eg && !(eg = table_get(t, GOAL))) return NOMEM;
                eg->g = ng;
                eg->parent = p;
                Item it = {ng, -ng, GOAL};
                if (heap_push(h, it)) return NOMEM;
            }
        }
    }
    return NO_PATH;
}

static int parse_links(PyObject *links, long long *nodes, double *d, int *n, long long nmask) {
    PyObject *seq = PySequence_Fast(links, "links must be a sequence of (node, distance)");
    if (!seq) return -1;
    const Py_ssize_t len = PySequence_Fast_GET_SIZE(seq);
    if (len > MAX_LINKS) {
        Py_DECREF(seq);
        PyErr_SetString(PyExc_ValueError, "too many virtual links");
        return -1;
    }
    for (Py_ssize_t i = 0; i < len; i++) {
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(seq, i), "Ld", &nodes[i], &d[i])) {
            Py_DECREF(seq);
            return -1;
        }
        if (nodes[i] < 0 || nodes[i] >= nmask) {
            Py_DECREF(seq);
            PyErr_SetString(PyExc_IndexError, "link node outside the lattice");
            return -1;
        }
    }
    *n = (int)len;
    Py_DECREF(seq);
    return 0;
}

static PyObject *lts_lattice_search(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *blk_obj, *mask_obj, *moves, *slinks, *glinks;
    Lattice q;
    double time_limit;
    if (!PyArg_ParseTuple(args, "SLLOLLLO(LLL)(LLL)OOdLd", &blk_obj, &q.fsx, &q.fsy, &mask_obj,
                          &q.lsx, &q.lsy, &q.K, &moves, &q.s[0], &q.s[1], &q.s[2], &q.g[0],
                          &q.g[1], &q.g[2], &slinks, &glinks, &q.w, &q.cap, &time_limit))
        return NULL;
    Search mv; /* the moves, parsed as the flat search's (the swept moves are not used) */
    if (parse_moves(moves, &mv)) return NULL;
    for (int i = 0; i < 26; i++) {
        q.off[i] = mv.off[i], q.cost[i] = mv.cost[i];
        q.dx[i] = mv.dx[i], q.dy[i] = mv.dy[i], q.dz[i] = mv.dz[i];
    }
    Py_buffer buf;
    if (PyObject_GetBuffer(mask_obj, &buf, PyBUF_SIMPLE)) return NULL;
    q.mask = (const uint32_t *)buf.buf;
    q.nmask = (long long)(buf.len / (Py_ssize_t)sizeof(uint32_t));
    q.blk = (const unsigned char *)PyBytes_AS_STRING(blk_obj);
    q.expansions = q.los_checks = 0;
    if (parse_links(slinks, q.sl, q.sld, &q.nsl, q.nmask) ||
        parse_links(glinks, q.gl, q.gld, &q.ngl, q.nmask)) {
        PyBuffer_Release(&buf);
        return NULL;
    }
    Table t;
    Heap h = {NULL, 0, 0};
    if (table_init(&t, 1 << 10)) {
        PyBuffer_Release(&buf);
        return PyErr_NoMemory();
    }
    int status;
    Py_BEGIN_ALLOW_THREADS
    q.deadline = time_limit < 0 ? -1.0 : now_s() + time_limit;
    status = run_lattice(&q, &t, &h);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&buf);
    free(h.a);
    const Entry *goal = status == FOUND ? table_find(&t, GOAL) : NULL;
    PyObject *res = result(status, &t, goal ? goal->parent : START, START, 0,
                           goal ? goal->g : INFINITY, q.expansions, q.los_checks);
    free(t.e);
    return res;
}

static PyMethodDef lts_methods[] = {
    {"search", lts_search, METH_VARARGS,
     "search(blk, sx, sy, moves, start, goal, weight, max_expansions, time_limit) -> "
     "(status, path, cost, expansions, los_checks): flat Lazy Theta* (see lazy_theta_star)."},
    {"lattice_search", lts_lattice_search, METH_VARARGS,
     "lattice_search(blk, fsx, fsy, mask, lsx, lsy, K, moves, start, goal, start_links, "
     "goal_links, weight, max_expansions, time_limit) -> (status, nodes, cost, expansions, "
     "los_checks): Lazy Theta* on an HLT* lattice level (see lattice_search)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef lts_module = {PyModuleDef_HEAD_INIT, "_lts",
                                        "Compiled Lazy Theta* searches of planner_pkg.", -1,
                                        lts_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__lts(void) { return PyModule_Create(&lts_module); }
