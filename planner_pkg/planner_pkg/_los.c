/* Optional compiled kernel of planner_pkg.line_of_sight: exact supercover line of sight
 * between two cell centres of a padded, flattened voxel grid.
 *
 * It is the same integer-key walk as the pure-Python reference
 * line_of_sight._visible_scalar (see that module's docstring for the arithmetic), 6-18x
 * faster per call; tests check both against an independent exact checker.  setup.py
 * builds it as the extension "planner_pkg._los" (optional: without it the Python code runs).
 *
 * visible(blk, sx, sy, x0, y0, z0, x1, y1, z1) -> bool
 *   blk: bytes, one byte per padded cell, nonzero = blocked;  sx, sy: flat strides of
 *   x and y (z stride 1);  (x0, y0, z0), (x1, y1, z1): padded cell coordinates.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

static PyObject *los_visible(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 9 || !PyBytes_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "visible(blk: bytes, sx, sy, x0, y0, z0, x1, y1, z1)");
        return NULL;
    }
    const unsigned char *blk = (const unsigned char *)PyBytes_AS_STRING(args[0]);
    const long long size = (long long)PyBytes_GET_SIZE(args[0]);
    long long v[8];
    for (int i = 0; i < 8; i++) {
        v[i] = PyLong_AsLongLong(args[i + 1]);
        if (v[i] == -1 && PyErr_Occurred()) return NULL;
    }
    const long long sx = v[0], sy = v[1];
    const long long dx = v[5] - v[2], dy = v[6] - v[3], dz = v[7] - v[4];
    const long long ax = dx >= 0 ? dx : -dx, ay = dy >= 0 ? dy : -dy, az = dz >= 0 ? dz : -dz;
    const long long tx = dx > 0 ? sx : -sx, ty = dy > 0 ? sy : -sy, tz = dz > 0 ? 1 : -1;
    /* every touched cell lies in the box spanned by the two end cells; with positive
     * strides its flat indices lie between those of its min and max corners */
    const long long lo = (dx >= 0 ? v[2] : v[5]) * sx + (dy >= 0 ? v[3] : v[6]) * sy +
                         (dz >= 0 ? v[4] : v[7]);
    const long long hi = (dx >= 0 ? v[5] : v[2]) * sx + (dy >= 0 ? v[6] : v[3]) * sy +
                         (dz >= 0 ? v[7] : v[4]);
    if (sx <= 0 || sy <= 0 || v[2] < 0 || v[3] < 0 || v[4] < 0 || v[5] < 0 || v[6] < 0 ||
        v[7] < 0 || lo < 0 || hi >= size) {
        PyErr_SetString(PyExc_IndexError, "cell outside the grid");
        return NULL;
    }
    long long cur = v[2] * sx + v[3] * sy + v[4];
    const long long INF = INT64_MAX;
    const long long p = (ax ? ax : 1) * (ay ? ay : 1) * (az ? az : 1);
    /* next crossing key per axis, its increment, and the key of its last crossing */
    const long long ix = ax ? 2 * (p / ax) : 0, iy = ay ? 2 * (p / ay) : 0, iz = az ? 2 * (p / az) : 0;
    long long kx = ax ? ix / 2 : INF, ky = ay ? iy / 2 : INF, kz = az ? iz / 2 : INF;
    const long long ex = ax ? kx + ix * (ax - 1) : INF, ey = ay ? ky + iy * (ay - 1) : INF,
                    ez = az ? kz + iz * (az - 1) : INF;
    if (blk[cur]) Py_RETURN_FALSE;
    for (;;) {
        long long m = kx < ky ? kx : ky;
        if (kz < m) m = kz;
        if (m == INF) Py_RETURN_TRUE;
        const int bx = kx == m, by = ky == m, bz = kz == m;
        if (bx + by + bz > 1) {
            /* through a voxel edge (2 axes) or corner (3 axes): every voxel around it */
            for (int c = 1; c < 8; c++) {
                if (((c & 1) && !bx) || ((c & 2) && !by) || ((c & 4) && !bz)) continue;
                if (blk[cur + ((c & 1) ? tx : 0) + ((c & 2) ? ty : 0) + ((c & 4) ? tz : 0)])
                    Py_RETURN_FALSE;
            }
        }
        cur += (bx ? tx : 0) + (by ? ty : 0) + (bz ? tz : 0);
        if (blk[cur]) Py_RETURN_FALSE;
        if (bx) kx = kx != ex ? kx + ix : INF;
        if (by) ky = ky != ey ? ky + iy : INF;
        if (bz) kz = kz != ez ? kz + iz : INF;
    }
}

static PyMethodDef los_methods[] = {
    {"visible", (PyCFunction)(void (*)(void))los_visible, METH_FASTCALL,
     "visible(blk, sx, sy, x0, y0, z0, x1, y1, z1) -> bool: exact supercover line of sight "
     "between padded cells of a padded flat voxel grid (bytes, nonzero = blocked)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef los_module = {PyModuleDef_HEAD_INIT, "_los",
                                        "Compiled line-of-sight kernel of planner_pkg.", -1,
                                        los_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__los(void) { return PyModule_Create(&los_module); }
