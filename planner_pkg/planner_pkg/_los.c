/* Optional compiled kernel of planner_pkg.line_of_sight: exact supercover line of sight
 * between two cell centres of a padded, flattened voxel grid.
 *
 * It is the walk of _los_walk.h (the same integer-key walk as the pure-Python reference
 * line_of_sight._visible_scalar), 6-18x faster per call; tests check both against an
 * independent exact checker.  setup.py builds it as the extension "planner_pkg._los"
 * (optional: without it the Python code runs).
 *
 * visible(blk, sx, sy, x0, y0, z0, x1, y1, z1) -> bool
 *   blk: bytes, one byte per padded cell, nonzero = blocked;  sx, sy: flat strides of
 *   x and y (z stride 1);  (x0, y0, z0), (x1, y1, z1): padded cell coordinates.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#include "_los_walk.h"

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
    return PyBool_FromLong(los_walk(blk, sx, sy, v[2], v[3], v[4], v[5], v[6], v[7]));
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
