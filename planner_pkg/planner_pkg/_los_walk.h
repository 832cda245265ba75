/* The exact supercover line-of-sight walk shared by the compiled kernels (_los.c, _lts.c).
 *
 * Same integer-key walk as the pure-Python reference line_of_sight._visible_scalar (see that
 * module's docstring for the arithmetic).  The caller guarantees that both end cells lie in
 * the padded grid (every touched cell then lies in their bounding box).
 */
#ifndef PLANNER_PKG_LOS_WALK_H
#define PLANNER_PKG_LOS_WALK_H
#include <stdint.h>

/* 1 iff every voxel the segment between the centres of padded cells (x0, y0, z0) and
 * (x1, y1, z1) touches is free in blk (one byte per padded cell, nonzero = blocked). */
static inline int los_walk(const unsigned char *blk, long long sx, long long sy, long long x0,
                           long long y0, long long z0, long long x1, long long y1,
                           long long z1) {
    const long long dx = x1 - x0, dy = y1 - y0, dz = z1 - z0;
    const long long ax = dx >= 0 ? dx : -dx, ay = dy >= 0 ? dy : -dy, az = dz >= 0 ? dz : -dz;
    const long long tx = dx > 0 ? sx : -sx, ty = dy > 0 ? sy : -sy, tz = dz > 0 ? 1 : -1;
    long long cur = x0 * sx + y0 * sy + z0;
    const long long INF = INT64_MAX;
    const long long p = (ax ? ax : 1) * (ay ? ay : 1) * (az ? az : 1);
    /* next crossing key per axis, its increment, and the key of its last crossing */
    const long long ix = ax ? 2 * (p / ax) : 0, iy = ay ? 2 * (p / ay) : 0, iz = az ? 2 * (p / az) : 0;
    long long kx = ax ? ix / 2 : INF, ky = ay ? iy / 2 : INF, kz = az ? iz / 2 : INF;
    const long long ex = ax ? kx + ix * (ax - 1) : INF, ey = ay ? ky + iy * (ay - 1) : INF,
                    ez = az ? kz + iz * (az - 1) : INF;
    if (blk[cur]) return 0;
    for (;;) {
        long long m = kx < ky ? kx : ky;
        if (kz < m) m = kz;
        if (m == INF) return 1;
        const int bx = kx == m, by = ky == m, bz = kz == m;
        if (bx + by + bz > 1) {
            /* through a voxel edge (2 axes) or corner (3 axes): every voxel around it */
            for (int c = 1; c < 8; c++) {
                if (((c & 1) && !bx) || ((c & 2) && !by) || ((c & 4) && !bz)) continue;
                if (blk[cur + ((c & 1) ? tx : 0) + ((c & 2) ? ty : 0) + ((c & 4) ? tz : 0)])
                    return 0;
            }
        }
        cur += (bx ? tx : 0) + (by ? ty : 0) + (bz ? tz : 0);
        if (blk[cur]) return 0;
        if (bx) kx = kx != ex ? kx + ix : INF;
        if (by) ky = ky != ey ? ky + iy : INF;
        if (bz) kz = kz != ez ? kz + iz : INF;
    }
}
#endif
