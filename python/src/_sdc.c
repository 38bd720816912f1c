/* sdc._sdc - the CPython extension under the sdc Python package (python/sdc/__init__.py).
 *
 * A thin layer over the public headers: it turns numpy arrays into sdc_grid / sdc_mesh views
 * (no copy where the layout already matches), calls the library with the GIL released, and
 * turns sdc_status + sdc_diag into Python exceptions. Argument checking that reads best in
 * Python (dtypes, shapes, keyword defaults) is done by the package's wrapper functions; every
 * check that guards memory safety is repeated here, so calling _sdc directly cannot crash.
 *
 * Outputs: vertex and index arrays are numpy arrays that take over the library's malloc'ed
 * buffers (a capsule owning the buffer is the array's base), so nothing is copied. Indices are
 * the library's uint32, exposed as int32 when every index fits (nv <= INT32_MAX: the same bits),
 * else converted to int64. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "sdc/image.h"
#include "sdc/sdc.h"

/* ---- exceptions ---------------------------------------------------------------------------- */

static PyObject *Error;            /* sdc.Error(Exception): every library failure */
static PyObject *InvalidError;     /* SDC_ERR_INVALID      (Error, ValueError) */
static PyObject *FormatError;      /* SDC_ERR_FORMAT       (Error, ValueError) */
static PyObject *NumericError;     /* SDC_ERR_NUMERIC      (Error, ValueError) */
static PyObject *UnsupportedError; /* SDC_ERR_UNSUPPORTED  (Error, ValueError) */
static PyObject *RangeError;       /* SDC_ERR_RANGE        (Error, ValueError) */
static PyObject *FileError;        /* SDC_ERR_IO           (Error, OSError) */
static PyObject *NoMemoryError;    /* SDC_ERR_NOMEM        (Error, MemoryError) */

static const char *status_name(sdc_status st)
{
    switch (st) {
    case SDC_OK: return "SDC_OK";
    case SDC_ERR_NOMEM: return "SDC_ERR_NOMEM";
    case SDC_ERR_IO: return "SDC_ERR_IO";
    case SDC_ERR_FORMAT: return "SDC_ERR_FORMAT";
    case SDC_ERR_INVALID: return "SDC_ERR_INVALID";
    case SDC_ERR_NUMERIC: return "SDC_ERR_NUMERIC";
    case SDC_ERR_UNSUPPORTED: return "SDC_ERR_UNSUPPORTED";
    case SDC_ERR_RANGE: return "SDC_ERR_RANGE";
    }
    return "SDC_ERR_UNKNOWN";
}

static PyObject *status_type(sdc_status st)
{
    switch (st) {
    case SDC_ERR_NOMEM: return NoMemoryError;
    case SDC_ERR_IO: return FileError;
    case SDC_ERR_FORMAT: return FormatError;
    case SDC_ERR_INVALID: return InvalidError;
    case SDC_ERR_NUMERIC: return NumericError;
    case SDC_ERR_UNSUPPORTED: return UnsupportedError;
    case SDC_ERR_RANGE: return RangeError;
    default: return Error;
    }
}

static void set_attr(PyObject *exc, const char *name, PyObject *v)
{
    if (v) {
        PyObject_SetAttrString(exc, name, v);
        Py_DECREF(v);
    }
}

/* Raises the exception of st. The message is `what: ` (when what is not NULL) + the diag's
 * message when it has one, else the status's sentence. Attributes: status (the SDC_ERR_* name),
 * line and offset (from diag; 0 and -1 without one), filename (the path, for file calls). */
static PyObject *raise_status(sdc_status st, const sdc_diag *d, const char *what,
                              const char *path)
{
    const char *msg = d && d->msg[0] ? d->msg : sdc_status_str(st);
    PyObject *text = what ? PyUnicode_FromFormat("%s: %s", what, msg) : PyUnicode_FromString(msg);
    if (!text) return NULL;
    PyObject *exc = PyObject_CallOneArg(status_type(st), text);
    Py_DECREF(text);
    if (!exc) return NULL;
    set_attr(exc, "status", PyUnicode_FromString(status_name(st)));
    set_attr(exc, "line", PyLong_FromLong(d ? d->line : 0));
    set_attr(exc, "offset", PyLong_FromLongLong(d ? d->offset : -1));
    if (path) set_attr(exc, "filename", PyUnicode_DecodeFSDefault(path));
    PyErr_Clear(); /* a failed attribute set must not mask the real error */
    PyErr_SetObject((PyObject *)Py_TYPE(exc), exc);
    Py_DECREF(exc);
    return NULL;
}

static PyObject *raise_msg(PyObject *type, const char *msg)
{
    PyErr_SetString(type, msg);
    return NULL;
}

/* ---- helpers ------------------------------------------------------------------------------- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* threads <= 0: every processor, as the CLI's default. */
static int resolve_threads(int threads)
{
    if (threads > 0) return threads > 1024 ? 1024 : threads;
#ifdef _OPENMP
    int n = omp_get_num_procs();
    return n > 0 ? n : 1;
#else
    return 1;
#endif
}

static void free_capsule(PyObject *cap)
{
    free(PyCapsule_GetPointer(cap, "sdc.buffer"));
}

/* A new (n, 3) array of `type` over buf (malloc'ed), which the array then owns: on failure buf
 * is freed. buf may be NULL when n == 0. */
static PyObject *adopt(void *buf, size_t n, int type)
{
    npy_intp dims[2] = { (npy_intp)n, 3 };
    if (n == 0 || !buf) {
        free(buf);
        return PyArray_ZEROS(2, dims, type, 0);
    }
    PyObject *arr = PyArray_SimpleNewFromData(2, dims, type, buf);
    if (!arr) {
        free(buf);
        return NULL;
    }
    PyObject *cap = PyCapsule_New(buf, "sdc.buffer", free_capsule);
    if (!cap) {
        free(buf);
        /* the array does not own buf: make it point nowhere harmful */
        Py_DECREF(arr);
        return NULL;
    }
    if (PyArray_SetBaseObject((PyArrayObject *)arr, cap) < 0) {
        Py_DECREF(cap); /* frees buf */
        Py_DECREF(arr);
        return NULL;
    }
    return arr;
}

/* (verts, faces) from a mesh, taking over its buffers (the mesh is left zeroed). */
static PyObject *mesh_to_arrays(sdc_mesh *m)
{
    float *v = m->verts;
    uint32_t *t = m->tris;
    size_t nv = m->nv, nt = m->nt;
    memset(m, 0, sizeof *m);
    PyObject *faces;
    if (nv <= (size_t)INT32_MAX) {
        faces = adopt(t, nt, NPY_INT32);
    } else {
        npy_intp dims[2] = { (npy_intp)nt, 3 };
        faces = PyArray_SimpleNew(2, dims, NPY_INT64);
        if (faces) {
            int64_t *o = (int64_t *)PyArray_DATA((PyArrayObject *)faces);
            for (size_t i = 0; i < 3 * nt; i++) o[i] = t[i];
        }
        free(t);
    }
    if (!faces) {
        free(v);
        return NULL;
    }
    PyObject *verts = adopt(v, nv, NPY_FLOAT32);
    if (!verts) {
        Py_DECREF(faces);
        return NULL;
    }
    PyObject *r = PyTuple_Pack(2, verts, faces);
    Py_DECREF(verts);
    Py_DECREF(faces);
    return r;
}

/* The array as a read-only view of a 3-D float32 C-contiguous volume: *out borrows its data. */
static int grid_view(PyObject *obj, PyArrayObject **arr, sdc_grid *g, const char *name)
{
    if (!PyArray_Check(obj) || PyArray_TYPE((PyArrayObject *)obj) != NPY_FLOAT32 ||
        PyArray_NDIM((PyArrayObject *)obj) != 3 ||
        !PyArray_ISCARRAY_RO((PyArrayObject *)obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be a 3-D C-contiguous float32 numpy array", name);
        return -1;
    }
    PyArrayObject *a = (PyArrayObject *)obj;
    npy_intp *dims = PyArray_DIMS(a);
    if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2) {
        PyErr_Format(PyExc_ValueError, "%s has shape (%zd, %zd, %zd): sdc needs at least 2 nodes "
                     "on every axis", name, (Py_ssize_t)dims[0], (Py_ssize_t)dims[1],
                     (Py_ssize_t)dims[2]);
        return -1;
    }
    size_t nx = (size_t)dims[0], ny = (size_t)dims[1], nz = (size_t)dims[2];
    if (nx > SDC_GRID_MAX_NODES / ny || nx * ny > SDC_GRID_MAX_NODES / nz) {
        PyErr_Format(RangeError, "%s has shape (%zu, %zu, %zu): more than the %zu nodes sdc "
                     "accepts", name, nx, ny, nz, (size_t)SDC_GRID_MAX_NODES);
        return -1;
    }
    memset(g, 0, sizeof *g);
    g->nx = nx;
    g->ny = ny;
    g->nz = nz;
    g->values = (float *)PyArray_DATA(a);
    *arr = a;
    return 0;
}

/* First non-finite value of the grid (index), or (size_t)-1: the float32 exponent test per
 * block of 64 Ki values (the loop vectorises), blocks in parallel, the smallest bad index
 * kept (so the answer does not depend on the thread count). 256^3 values (64 MiB) take a few
 * ms per thread. */
static size_t first_nonfinite(const float *v, size_t n, int threads)
{
    const size_t block = (size_t)1 << 16;
    long long nb = (long long)((n + block - 1) / block);
    size_t first = (size_t)-1;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(min : first)
    for (long long b = 0; b < nb; b++) {
        size_t s = (size_t)b * block, e = s + block < n ? s + block : n;
        uint32_t bad = 0;
        for (size_t i = s; i < e; i++) {
            uint32_t u;
            memcpy(&u, &v[i], 4);
            bad |= (uint32_t)((u & 0x7f800000u) == 0x7f800000u);
        }
        if (bad)
            for (size_t i = s; i < e; i++)
                if (!isfinite(v[i])) {
                    if (i < first) first = i;
                    break;
                }
    }
    return first;
}

static int check_finite(const sdc_grid *g, const char *name, int threads)
{
    size_t n = g->nx * g->ny * g->nz, bad;
    Py_BEGIN_ALLOW_THREADS
    bad = first_nonfinite(g->values, n, threads);
    Py_END_ALLOW_THREADS
    if (bad == (size_t)-1) return 0;
    size_t k = bad % g->nz, j = bad / g->nz % g->ny, i = bad / g->nz / g->ny;
    double v = g->values[bad];
    PyErr_Format(NumericError, "%s[%zu, %zu, %zu] is %s: sdc needs finite values (a float64 "
                 "value beyond the float32 range becomes infinite)", name, i, j, k,
                 isnan(v) ? "NaN" : v > 0 ? "+inf" : "-inf");
    return -1;
}

/* A mesh viewing verts (float32 (V,3) C-contiguous) and faces ((F,3) C-contiguous int32,
 * uint32, int64 or uint64). Indices are checked (0 <= index < V); int32 and uint32 are viewed,
 * others converted into *owned (free() it). Vertices are checked by the library. */
static int mesh_view(PyObject *vo, PyObject *fo, sdc_mesh *m, uint32_t **owned, const char *name)
{
    *owned = NULL;
    memset(m, 0, sizeof *m);
    if (!PyArray_Check(vo) || PyArray_TYPE((PyArrayObject *)vo) != NPY_FLOAT32 ||
        PyArray_NDIM((PyArrayObject *)vo) != 2 || PyArray_DIM((PyArrayObject *)vo, 1) != 3 ||
        !PyArray_ISCARRAY_RO((PyArrayObject *)vo)) {
        PyErr_Format(PyExc_TypeError, "%s vertices must be a C-contiguous float32 (V, 3) array",
                     name);
        return -1;
    }
    if (!PyArray_Check(fo) || PyArray_NDIM((PyArrayObject *)fo) != 2 ||
        PyArray_DIM((PyArrayObject *)fo, 1) != 3 || !PyArray_ISCARRAY_RO((PyArrayObject *)fo)) {
        PyErr_Format(PyExc_TypeError, "%s faces must be a C-contiguous (F, 3) integer array", name);
        return -1;
    }
    PyArrayObject *va = (PyArrayObject *)vo, *fa = (PyArrayObject *)fo;
    size_t nv = (size_t)PyArray_DIM(va, 0), nt = (size_t)PyArray_DIM(fa, 0);
    if (nv > UINT32_MAX) {
        PyErr_Format(RangeError, "%s has %zu vertices: sdc meshes hold at most 2^32-1", name, nv);
        return -1;
    }
    int type = PyArray_TYPE(fa);
    const void *src = PyArray_DATA(fa);
    size_t n = 3 * nt, bad = (size_t)-1;
    long long badv = 0;
    if (type == NPY_INT32 || type == NPY_UINT32) {
        const uint32_t *t = src;
        int sgn = type == NPY_INT32;
        for (size_t i = 0; i < n; i++)
            if (t[i] >= nv || (sgn && ((const int32_t *)src)[i] < 0)) {
                bad = i;
                badv = type == NPY_INT32 ? (long long)((const int32_t *)src)[i] : (long long)t[i];
                break;
            }
        m->tris = (uint32_t *)src;
    } else if (type == NPY_INT64 || type == NPY_UINT64) {
        uint32_t *t = n ? malloc(n * sizeof *t) : NULL;
        if (n && !t) {
            PyErr_NoMemory();
            return -1;
        }
        for (size_t i = 0; i < n; i++) {
            uint64_t u = ((const uint64_t *)src)[i]; /* negative int64 -> huge */
            if (u >= nv) {
                bad = i;
                badv = (long long)u;
                break;
            }
            t[i] = (uint32_t)u;
        }
        *owned = t;
        m->tris = t;
    } else {
        PyErr_Format(PyExc_TypeError, "%s faces must be int32, uint32, int64 or uint64", name);
        return -1;
    }
    if (bad != (size_t)-1) {
        free(*owned);
        *owned = NULL;
        memset(m, 0, sizeof *m);
        if (type == NPY_UINT64) badv = (long long)((const uint64_t *)src)[bad];
        PyErr_Format(InvalidError, "%s faces[%zu, %zu] = %lld is not a vertex index (%zu "
                     "vertices)", name, bad / 3, bad % 3, badv, nv);
        return -1;
    }
    m->nv = nv;
    m->nt = nt;
    m->cap_v = nv;
    m->cap_t = nt;
    m->verts = (float *)PyArray_DATA(va);
    return 0;
}

static int parse_vec3(PyObject *o, double v[3], const char *name)
{
    PyObject *seq = PySequence_Fast(o, "");
    if (!seq) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "%s must be a sequence of 3 numbers", name);
        return -1;
    }
    if (PySequence_Fast_GET_SIZE(seq) != 3) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "%s must have 3 numbers (x, y, z)", name);
        return -1;
    }
    for (int a = 0; a < 3; a++) {
        v[a] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, a));
        if (v[a] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
    }
    Py_DECREF(seq);
    return 0;
}

static int dict_set(PyObject *d, const char *k, PyObject *v)
{
    if (!v) return -1;
    int r = PyDict_SetItemString(d, k, v);
    Py_DECREF(v);
    return r;
}
#define SET_SIZE(d, k, v) dict_set(d, k, PyLong_FromSize_t(v))
#define SET_F(d, k, v) dict_set(d, k, PyFloat_FromDouble(v))
#define SET_I(d, k, v) dict_set(d, k, PyLong_FromLong((long)(v)))
#define SET_S(d, k, v) dict_set(d, k, PyUnicode_FromString(v))

static PyObject *vec3(const double v[3])
{
    return Py_BuildValue("(ddd)", v[0], v[1], v[2]);
}

/* Sets the geometry from origin_o/spacing_o (sequences of 3 numbers) and checks it. */
static int grid_frame(sdc_grid *g, PyObject *origin_o, PyObject *spacing_o)
{
    if (parse_vec3(origin_o, g->origin, "origin") || parse_vec3(spacing_o, g->spacing, "spacing"))
        return -1;
    g->has_geometry = 1;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_grid_check_geometry(g, &d);
    if (st) {
        raise_status(st, &d, "unusable spacing/origin", NULL);
        return -1;
    }
    return 0;
}

/* A new 3-D float32 array that takes over g's values (malloc'ed): on failure they are freed. */
static PyObject *grid_to_array(sdc_grid *g)
{
    npy_intp dims[3] = { (npy_intp)g->nx, (npy_intp)g->ny, (npy_intp)g->nz };
    PyObject *arr = PyArray_SimpleNewFromData(3, dims, NPY_FLOAT32, g->values);
    PyObject *cap = arr ? PyCapsule_New(g->values, "sdc.buffer", free_capsule) : NULL;
    if (!cap || PyArray_SetBaseObject((PyArrayObject *)arr, cap) < 0) {
        if (!cap) free(g->values);
        else Py_DECREF(cap);
        Py_XDECREF(arr);
        return NULL;
    }
    return arr;
}

/* Reads the file at path_b (PyUnicode_FSConverter's bytes, released here) with the GIL released:
 * a grid into *grid (sdc_grid_read), or with grid NULL a mesh into *mesh (sdc_mesh_read). */
static int read_path(PyObject *path_b, sdc_grid *grid, sdc_mesh *mesh)
{
    const char *path = PyBytes_AS_STRING(path_b);
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    Py_BEGIN_ALLOW_THREADS
    st = grid ? sdc_grid_read(grid, path, &d) : sdc_mesh_read(mesh, path, &d);
    Py_END_ALLOW_THREADS
    if (st) raise_status(st, &d, NULL, path);
    Py_DECREF(path_b);
    return st ? -1 : 0;
}

/* Reads the model at model_o (a path), or with None the built-in model `builtin`, with the GIL
 * released; on failure raises with the file's (or the built-in's) diagnostic. */
static int load_model(PyObject *model_o, const char *builtin, sdc_nn_model *model)
{
    PyObject *path_b = NULL;
    if (model_o != Py_None && !PyUnicode_FSConverter(model_o, &path_b)) return -1;
    const char *path = path_b ? PyBytes_AS_STRING(path_b) : NULL;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    Py_BEGIN_ALLOW_THREADS
    st = path ? sdc_nn_model_read(model, path, &d) : sdc_nn_model_builtin(model, builtin, &d);
    Py_END_ALLOW_THREADS
    if (st) raise_status(st, &d, path ? NULL : "built-in model", path);
    Py_XDECREF(path_b);
    return st ? -1 : 0;
}

/* ---- mesh ----------------------------------------------------------------------------------
 * py_mesh is a straight list of stages: the arguments (mesh_parse_args, mesh_check_method), the
 * grid view in its frame (mesh_grid) and its values (mesh_values), the model (mesh_model), the
 * CLI's grid checks (mesh_grid_checks), one mesher run (mesh_run_sdc / _dc / _mc, each building
 * its options), the untangling pass (mesh_untangle) and the result (mesh_result). Each stage
 * raises and returns -1 (NULL) on failure; py_mesh frees what they made at its one exit. */

PyDoc_STRVAR(mesh_doc,
"_mesh(volume, level, origin, spacing, method, threads, model, refine, refine_lr,\n"
"      refine_noisy, clamp, weld, bounds, gate_lo, gate_hi, orient, manifold, no_si,\n"
"      density, gnoise_lo, gnoise_hi, thin) -> (verts, faces, stats)\n\n"
"volume: 3-D C-contiguous float32; bounds: None or ((lo), (hi)), which then replaces\n"
"origin/spacing exactly as sdc_grid_set_bounds (the CLI's --bounds); gate_lo < 0: the\n"
"library's default gate, else the gate in degrees (0, 0: off); orient: run the orientation\n"
"check (stats inside_out, occupancy); no_si: 1, 0, or -1 for the method's default (1 for\n"
"an SDC model, else 0); gnoise_lo < 0: the gate's default noise fade, else the fade in cells\n"
"(0, 0: off); thin: 1 (close thin features), 0, or -1 for the method's default (on for an\n"
"SDC model of a distance field unless the grid looks noisy). Use sdc.mesh.");

/* _mesh's arguments in mesh_doc's order, and what the checks derive from them. */
typedef struct mesh_args {
    PyObject *vol, *origin_o, *spacing_o, *bounds_o, *model_o;
    double level, refine_lr, gate_lo, gate_hi, gnoise_lo, gnoise_hi;
    const char *method;
    int threads, refine, refine_noisy, clamp, weld, orient, manifold, no_si, density, thin;
    int gate_set, gnoise_set;                 /* a gate or a noise fade given: SDC only */
    int is_mc, is_dc, is_dmc, is_sdc, is_ndc; /* dmc is also a dc method, ndc also an sdc one */
} mesh_args;

/* The argument tuple, and the ranges of the gate and of its noise fade. */
static int mesh_parse_args(PyObject *args, mesh_args *A)
{
    memset(A, 0, sizeof *A);
    if (!PyArg_ParseTuple(args, "OdOOsiOidpppOddppipddi", &A->vol, &A->level, &A->origin_o,
                          &A->spacing_o, &A->method, &A->threads, &A->model_o, &A->refine,
                          &A->refine_lr, &A->refine_noisy, &A->clamp, &A->weld, &A->bounds_o,
                          &A->gate_lo, &A->gate_hi, &A->orient, &A->manifold, &A->no_si,
                          &A->density, &A->gnoise_lo, &A->gnoise_hi, &A->thin))
        return -1;
    A->gnoise_set = A->gnoise_lo >= 0.0;
    if (A->gnoise_set && !(A->gnoise_lo == 0.0 && A->gnoise_hi == 0.0) &&
        !(A->gnoise_hi > A->gnoise_lo && isfinite(A->gnoise_hi))) {
        raise_msg(PyExc_ValueError, "gate_noise must be (lo, hi) in cells with 0 <= lo < hi, or "
                  "False (off)");
        return -1;
    }
    A->gate_set = A->gate_lo >= 0.0 || A->gnoise_set;
    if (A->gate_lo >= 0.0 && !(A->gate_lo == 0.0 && A->gate_hi == 0.0) &&
        !(A->gate_hi > A->gate_lo && A->gate_hi <= 180.0 && isfinite(A->gate_lo))) {
        raise_msg(PyExc_ValueError, "gate must be (lo, hi) in degrees with 0 <= lo < hi <= 180, "
                  "or False (off)");
        return -1;
    }
    return 0;
}

/* The volume as a grid view (*g borrows its data), the level (a float32 number), and the frame:
 * bounds exactly as sdc_grid_set_bounds (the CLI's --bounds), else origin/spacing. */
static int mesh_grid(const mesh_args *A, sdc_grid *g)
{
    PyArrayObject *arr;
    if (grid_view(A->vol, &arr, g, "volume")) return -1;
    if (!isfinite(A->level) || fabs(A->level) > 3.4028234663852886e38) {
        raise_msg(PyExc_ValueError, "level must be a finite float32 number");
        return -1;
    }
    if (A->bounds_o == Py_None) return grid_frame(g, A->origin_o, A->spacing_o);
    PyObject *lo_o, *hi_o;
    double lo[3], hi[3];
    if (!PyArg_ParseTuple(A->bounds_o, "OO", &lo_o, &hi_o)) return -1;
    if (parse_vec3(lo_o, lo, "bounds[0]") || parse_vec3(hi_o, hi, "bounds[1]")) return -1;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_grid_check_bounds(g, lo, hi, &d);
    if (st) {
        raise_status(st, &d, "unusable bounds", NULL);
        return -1;
    }
    sdc_grid_set_bounds(g, lo, hi);
    return 0;
}

/* The method, and the options that apply to some methods only. */
static int mesh_check_method(mesh_args *A)
{
    A->is_mc = strcmp(A->method, "mc") == 0;
    A->is_dmc = strcmp(A->method, "dmc") == 0;
    A->is_dc = strcmp(A->method, "dc") == 0 || A->is_dmc;
    if (A->is_dmc) A->manifold = 1; /* DMC is the manifold connectivity with mass points */
    A->is_ndc = strcmp(A->method, "ndc") == 0;
    A->is_sdc = strcmp(A->method, "sdc") == 0 || A->is_ndc;
    const char *bad = NULL;
    if (!A->is_mc && !A->is_dc && !A->is_sdc) {
        PyErr_Format(PyExc_ValueError, "unknown method '%s' (use 'sdc', 'ndc', 'mc', 'dc' or "
                     "'dmc')", A->method);
        return -1;
    }
    if ((A->manifold || A->no_si > 0) && A->is_mc)
        bad = "manifold and no_self_intersections apply to the dual methods (sdc, ndc, dc, dmc) "
              "only";
    else if (A->is_dmc && A->clamp) bad = "clamp applies to method 'dc' only";
    else if (A->model_o != Py_None && !A->is_sdc)
        bad = "model applies to method 'sdc' or 'ndc' only";
    else if (A->refine < 0 || A->refine > 100000)
        bad = "refine must be a step count in 0..100000";
    else if (A->refine && !A->is_sdc) bad = "refine applies to method 'sdc' or 'ndc' only";
    else if (!(A->refine_lr >= 0.0 && A->refine_lr <= 1.0))
        bad = "refine_lr must be a rate in (0, 1] cells per step (0: the default)";
    else if (A->clamp && !A->is_dc) bad = "clamp applies to method 'dc' only";
    else if (!A->weld && !A->is_mc) bad = "weld=False applies to method 'mc' only";
    if (bad) raise_msg(PyExc_ValueError, bad);
    return bad ? -1 : 0;
}

/* The values: non-finite ones, and field = "density". The dual methods' sdc_dual_build refuses
 * any non-finite value (SDC_ERR_NUMERIC), so for them the pass naming the first one runs only
 * on that error (mesh_untangle); MC refuses only those on crossed edges (elsewhere NaN counts
 * as outside), so the pass runs first there. With density the distance estimate
 * (v - level) / |grad v| replaces the values, at level 0 (`sdc mesh --field density`), in
 * dg's buffer (the caller frees it). */
static int mesh_values(mesh_args *A, sdc_grid *g, sdc_grid *dg)
{
    if ((A->is_mc || A->density) && check_finite(g, "volume", A->threads)) return -1;
    if (!A->density) return 0;
    sdc_status ds;
    Py_BEGIN_ALLOW_THREADS
    ds = sdc_grid_distance_estimate(g, A->level, A->threads, dg);
    Py_END_ALLOW_THREADS
    if (ds) {
        raise_status(ds, NULL, "field='density'", NULL);
        return -1;
    }
    g->values = dg->values;
    A->level = 0.0;
    return 0;
}

/* SDC/NDC: the model (model_o's file, else the method's built-in one), the checks that need its
 * head, and no_si's default (on for an SDC model); the other methods: no gate, no_si off. On
 * failure *model is left freed. */
static int mesh_model(mesh_args *A, sdc_nn_model *model)
{
    if (!A->is_sdc) {
        if (A->gate_set) {
            raise_msg(PyExc_ValueError, "gate applies to method 'sdc' only");
            return -1;
        }
        if (A->no_si < 0) A->no_si = 0;
        if (A->thin < 0) A->thin = 0;
        return 0;
    }
    const char *builtin = A->is_ndc ? "ndc-default" : "sdc-default";
    if (load_model(A->model_o, builtin, model)) return -1;
    int linear = model->cfg.head == SDC_NN_HEAD_LINEAR;
    if (A->model_o == Py_None && linear != A->is_ndc) {
        PyErr_Format(Error, "the built-in model '%s' has the wrong head for method '%s'",
                     builtin, A->method);
    } else if (A->gate_set && linear) {
        PyErr_SetString(PyExc_ValueError, "gate applies to SDC models (method 'sdc') only");
    } else {
        if (A->no_si < 0) A->no_si = !linear; /* SDC models: self-intersection-free by default */
        /* and their thin features closed (2: unless the grid looks noisy), as `sdc mesh` */
        if (A->thin < 0) A->thin = !linear && !A->density ? 2 : 0;
        return 0;
    }
    sdc_nn_model_free(model);
    return -1;
}

/* The CLI's warnings (an inside-out grid; refinement of a noisy grid, then skipped), which
 * stats reports and the package turns into Python warnings. */
typedef struct mesh_checks {
    int inside_out, occupancy, refine_skipped;
    double sigma; /* the noise estimate in cells; -1: not estimated */
    double gscale; /* sdc_grid_gradient_scale for the learned methods; -1: not measured */
} mesh_checks;

static void mesh_grid_checks(mesh_args *A, const sdc_grid *g, mesh_checks *c)
{
    sdc_grid_orient o;
    c->inside_out = c->occupancy = 0;
    c->sigma = -1.0;
    c->gscale = -2.0; /* not measured (-1: too little surface to measure) */
    Py_BEGIN_ALLOW_THREADS
    if (A->orient && A->is_sdc && !A->density) {
        /* the learned methods read values as distances (`sdc mesh`'s scale warning) */
        sdc_grid_gradient gs;
        c->gscale = sdc_grid_gradient_scale(g, A->level, A->threads, &gs) == SDC_OK &&
                            gs.samples >= 64
                        ? gs.median
                        : -1.0;
    }
    if (A->orient && sdc_grid_orientation(g, A->level, &o) == SDC_OK) {
        c->inside_out = o.inside_out;
        c->occupancy = o.occupancy;
    }
    if ((A->refine && !A->refine_noisy) || A->thin == 2) {
        sdc_grid_noise ne;
        if (sdc_grid_noise_estimate(g, A->level, A->threads, &ne) == SDC_OK && ne.samples)
            c->sigma = ne.sigma;
    }
    Py_END_ALLOW_THREADS
    c->refine_skipped = A->refine && !A->refine_noisy && c->sigma >= SDC_REFINE_NOISY_SIGMA;
    if (c->refine_skipped) A->refine = 0;
}

/* Thin features (sdc_grid_thin_close) closed before the mesher, as `sdc mesh`; A->thin = 2 only
 * on a grid that reads as a distance field (noise estimate below SDC_THIN_NOISE_MAX, gradient
 * scale within SDC_GRID_SDF_SCALE_LO..HI where there is enough surface to measure it). The caller's volume is never written: the closed values go to
 * *owned (allocated here, or the density estimate's buffer, own = 1) and g points at them.
 * stats: thin (applied), thin_closed. */
static int mesh_thin(const mesh_args *A, sdc_grid *g, mesh_checks *c, float **owned,
                     int own, PyObject *stats)
{
    size_t closed = 0;
    sdc_status st = SDC_OK;
    int apply = A->thin != 0;
    Py_BEGIN_ALLOW_THREADS
    if (apply)
        st = sdc_grid_thin_count(g, A->level, SDC_THIN_RADIUS, SDC_THIN_DEPTH, A->threads, &closed);
    if (!st && closed && A->thin == 2) {
        /* the distance-field checks only when there is something to close */
        sdc_grid_gradient gs;
        if (c->gscale == -2.0)
            c->gscale = sdc_grid_gradient_scale(g, A->level, A->threads, &gs) == SDC_OK &&
                                gs.samples >= 64
                            ? gs.median
                            : -1.0;
        apply = c->sigma >= 0.0 && c->sigma < SDC_THIN_NOISE_MAX &&
                (c->gscale < 0.0 ||
                 (c->gscale >= SDC_GRID_SDF_SCALE_LO && c->gscale <= SDC_GRID_SDF_SCALE_HI));
    }
    if (!st && closed && apply) {
        size_t nn = g->nx * g->ny * g->nz;
        if (!own) {
            *owned = malloc(nn * sizeof(float));
            if (*owned) memcpy(*owned, g->values, nn * sizeof(float));
        }
        if (!*owned) st = SDC_ERR_NOMEM;
        else {
            g->values = *owned;
            st = sdc_grid_thin_close(g, A->level, SDC_THIN_RADIUS, SDC_THIN_DEPTH, A->threads,
                                     &closed);
        }
    }
    if (!apply) closed = 0;
    Py_END_ALLOW_THREADS
    if (st) {
        if (st != SDC_ERR_NUMERIC || !check_finite(g, "volume", A->threads))
            raise_status(st, NULL, "closing thin features", NULL);
        return -1;
    }
    if (SET_I(stats, "thin", apply) || SET_SIZE(stats, "thin_closed", closed)) return -1;
    return 0;
}

/* One mesher run: its mesh, status, the library call's wall time [t0, t1] and active cells. */
typedef struct mesh_run {
    sdc_mesh m;
    sdc_status st;
    double t0, t1;
    size_t active;
} mesh_run;

/* The learned mesher's options: the library's defaults (the smooth-region gate of an SDC
 * model), as `sdc mesh`, with the arguments given; an NDC model has no gate. */
static void mesh_sdc_options(const mesh_args *A, const sdc_nn_model *model, sdc_sdc_options *so)
{
    sdc_sdc_options_default(so);
    so->level = (float)A->level;
    so->threads = A->threads;
    so->refine = A->refine;
    so->refine_lr = A->refine_lr;
    if (A->gate_lo >= 0.0) {
        so->gate_lo = A->gate_lo;
        so->gate_hi = A->gate_hi;
    }
    if (A->gnoise_set) {
        so->gate_noise_lo = A->gnoise_lo;
        so->gate_noise_hi = A->gnoise_hi;
    }
    if (model->cfg.head == SDC_NN_HEAD_LINEAR) so->gate_lo = so->gate_hi = 0.0;
}

/* Each mesher run below fills R (R->st its status) and, when it succeeds, the method's stats;
 * -1 only when setting those fails. */
static int mesh_run_sdc(const mesh_args *A, const sdc_grid *g, const sdc_nn_model *model,
                        mesh_run *R, PyObject *stats)
{
    sdc_sdc_options so;
    mesh_sdc_options(A, model, &so);
    sdc_sdc_stats s;
    memset(&s, 0, sizeof s);
    Py_BEGIN_ALLOW_THREADS
    R->t0 = now_s();
    R->st = A->manifold ? sdc_sdc_extract_manifold(g, model, &so, &R->m, &s, NULL)
                        : sdc_sdc_extract(g, model, &so, &R->m, &s);
    R->t1 = now_s();
    Py_END_ALLOW_THREADS
    if (R->st) return 0;
    R->active = s.cells;
    sdc_nn_head head = model->cfg.head;
    if (SET_S(stats, "method", head == SDC_NN_HEAD_LINEAR ? "ndc" : "sdc") ||
        SET_S(stats, "head", head == SDC_NN_HEAD_LINEAR    ? "linear"
                             : head == SDC_NN_HEAD_SIGMOID ? "sigmoid"
                                                           : "residual") ||
        SET_SIZE(stats, "cells", s.cells) || SET_SIZE(stats, "quads", s.quads) ||
        SET_SIZE(stats, "clipped", s.clipped) || SET_I(stats, "refine_steps", A->refine) ||
        SET_SIZE(stats, "gated", s.gated) ||
        dict_set(stats, "gate", so.gate_hi > 0.0 ? Py_BuildValue("(dd)", so.gate_lo, so.gate_hi)
                                                 : (Py_INCREF(Py_None), Py_None)))
        return -1;
    if (A->refine &&
        (SET_F(stats, "loss_start", s.loss_start) || SET_F(stats, "loss_end", s.loss_end)))
        return -1;
    return 0;
}

/* DC, DMC, and DC with manifold connectivity. */
static int mesh_run_dc(const mesh_args *A, const sdc_grid *g, mesh_run *R, PyObject *stats)
{
    sdc_dc_options dop = { (float)A->level, A->clamp, 0.0, A->threads };
    sdc_dc_stats s;
    memset(&s, 0, sizeof s);
    Py_BEGIN_ALLOW_THREADS
    R->t0 = now_s();
    R->st = A->is_dmc     ? sdc_dmc_extract(g, &dop, &R->m, &s, NULL)
            : A->manifold ? sdc_dc_extract_manifold(g, &dop, &R->m, &s, NULL)
                          : sdc_dc_extract(g, &dop, &R->m, &s);
    R->t1 = now_s();
    Py_END_ALLOW_THREADS
    if (R->st) return 0;
    R->active = s.cells;
    if (SET_S(stats, "method", A->is_dmc ? "dmc" : "dc") || SET_SIZE(stats, "cells", s.cells) ||
        SET_SIZE(stats, "quads", s.quads) || SET_SIZE(stats, "fallbacks", s.fallbacks) ||
        SET_SIZE(stats, "clamped", s.clamped))
        return -1;
    return 0;
}

/* Marching Cubes, then (weld) the merge of its coincident vertices, timed together. */
static int mesh_run_mc(const mesh_args *A, const sdc_grid *g, mesh_run *R, PyObject *stats)
{
    sdc_mc_options mo = { (float)A->level, A->threads };
    sdc_mc_stats s;
    sdc_mesh_weld_stats ws = { 0, 0 };
    memset(&s, 0, sizeof s);
    Py_BEGIN_ALLOW_THREADS
    R->t0 = now_s();
    R->st = sdc_mc_extract(g, &mo, &R->m, &s);
    if (!R->st && A->weld) R->st = sdc_mesh_weld(&R->m, &ws);
    R->t1 = now_s();
    Py_END_ALLOW_THREADS
    if (R->st) return 0;
    R->active = s.cells_active;
    if (SET_S(stats, "method", "mc") || SET_SIZE(stats, "cells", s.cells_active) ||
        SET_SIZE(stats, "interior_vertices", s.interior_vertices) ||
        SET_SIZE(stats, "ambiguous_cells", s.ambiguous_cells) ||
        SET_SIZE(stats, "welded_vertices", ws.merged_vertices) ||
        SET_SIZE(stats, "dropped_triangles", ws.dropped_triangles))
        return -1;
    return 0;
}

/* no_si: the untangling pass over the mesher's output (stats si_before, si_after, moved); then
 * a failed run's error, naming the first non-finite value where that was the cause. */
static int mesh_untangle(const mesh_args *A, const sdc_grid *g, mesh_run *R, PyObject *stats)
{
    sdc_untangle_stats us;
    memset(&us, 0, sizeof us);
    if (!R->st && A->no_si) {
        Py_BEGIN_ALLOW_THREADS
        R->st = sdc_dual_untangle_mesh(g, (float)A->level, A->manifold, A->threads, &R->m, &us);
        Py_END_ALLOW_THREADS
    }
    if (R->st) {
        if (R->st != SDC_ERR_NUMERIC || !check_finite(g, "volume", A->threads))
            raise_status(R->st, NULL, "meshing failed", NULL);
        return -1;
    }
    if (A->no_si &&
        (SET_SIZE(stats, "si_before", us.si_before) || SET_SIZE(stats, "si_after", us.si_after) ||
         SET_SIZE(stats, "moved", us.moved)))
        return -1;
    return 0;
}

/* (verts, faces, stats) with the stats of every method, taking over R's mesh buffers. t_in: the
 * time before mesh_values (stats prepare_s: the grid passes before the mesher). */
static PyObject *mesh_result(const mesh_args *A, const sdc_grid *g, mesh_run *R,
                             const mesh_checks *c, double t_in, PyObject *stats)
{
    if (SET_SIZE(stats, "vertices", R->m.nv) || SET_SIZE(stats, "triangles", R->m.nt) ||
        SET_SIZE(stats, "active_cells", R->active) || SET_F(stats, "time_s", R->t1 - R->t0) ||
        SET_F(stats, "prepare_s", R->t0 - t_in) || SET_I(stats, "threads", A->threads) ||
        SET_I(stats, "inside_out", c->inside_out) || SET_I(stats, "occupancy", c->occupancy) ||
        SET_I(stats, "refine_skipped", c->refine_skipped) ||
        SET_F(stats, "noise_sigma", c->sigma < 0 ? NAN : c->sigma) ||
        SET_F(stats, "gradient_scale", c->gscale < 0 ? NAN : c->gscale) ||
        dict_set(stats, "origin", vec3(g->origin)) ||
        dict_set(stats, "spacing", vec3(g->spacing)))
        return NULL;
    PyObject *vf = mesh_to_arrays(&R->m);
    if (!vf) return NULL;
    PyObject *r = Py_BuildValue("(OOO)", PyTuple_GET_ITEM(vf, 0), PyTuple_GET_ITEM(vf, 1), stats);
    Py_DECREF(vf);
    return r;
}

static PyObject *py_mesh(PyObject *self, PyObject *args)
{
    mesh_args A;
    sdc_grid g;
    if (mesh_parse_args(args, &A) || mesh_grid(&A, &g) || mesh_check_method(&A)) return NULL;
    double t_in = now_s();
    A.threads = resolve_threads(A.threads);
    sdc_grid dg = { 0 };
    if (mesh_values(&A, &g, &dg)) return NULL;
    PyObject *r = NULL, *stats = PyDict_New();
    sdc_nn_model model = { 0 };
    float *thinned = NULL; /* the values with thin features closed, when the volume is the caller's */
    mesh_run R;
    memset(&R, 0, sizeof R);
    if (stats && !mesh_model(&A, &model)) {
        mesh_checks c;
        mesh_grid_checks(&A, &g, &c);
        int err = mesh_thin(&A, &g, &c, A.density ? &dg.values : &thinned, A.density, stats);
        if (!err)
            err = A.is_sdc  ? mesh_run_sdc(&A, &g, &model, &R, stats)
                  : A.is_dc ? mesh_run_dc(&A, &g, &R, stats)
                            : mesh_run_mc(&A, &g, &R, stats);
        sdc_nn_model_free(&model);
        if (!err && !mesh_untangle(&A, &g, &R, stats))
            r = mesh_result(&A, &g, &R, &c, t_in, stats);
    }
    sdc_mesh_free(&R.m);
    Py_XDECREF(stats);
    free(dg.values);
    free(thinned);
    return r;
}

/* ---- sdf ----------------------------------------------------------------------------------- */

static const char *sign_name(sdc_sdf_sign s)
{
    return s == SDC_SDF_SIGN_AUTO ? "propagated" : s == SDC_SDF_SIGN_WINDING ? "winding" : "none";
}

PyDoc_STRVAR(sdf_doc,
"_sdf(verts, faces, nodes, lo, hi, normalize, margin, sign, threads) -> (grid, stats)\n\n"
"verts float32 (V,3), faces (F,3) integers; nodes 3 ints >= 2; lo/hi the domain in the\n"
"transformed frame; normalize: map the mesh by sdc_sdf_normalize(margin) first. Use sdc.sdf.");

static PyObject *py_sdf(PyObject *self, PyObject *args)
{
    PyObject *vo, *fo, *nodes_o, *lo_o, *hi_o;
    int normalize, threads;
    double margin;
    const char *sign_s;
    if (!PyArg_ParseTuple(args, "OOOOOpdsi", &vo, &fo, &nodes_o, &lo_o, &hi_o, &normalize,
                          &margin, &sign_s, &threads))
        return NULL;
    sdc_sdf_domain dom;
    double nd[3];
    if (parse_vec3(nodes_o, nd, "nodes") || parse_vec3(lo_o, dom.lo, "lo") ||
        parse_vec3(hi_o, dom.hi, "hi"))
        return NULL;
    for (int a = 0; a < 3; a++) {
        if (!(nd[a] >= 2 && nd[a] <= (double)SDC_GRID_MAX_NODES) || nd[a] != floor(nd[a]))
            return raise_msg(PyExc_ValueError, "res must give 1 to 2^31-1 cells per axis");
        dom.nodes[a] = (size_t)nd[a];
    }
    if (dom.nodes[0] > SDC_GRID_MAX_NODES / dom.nodes[1] ||
        dom.nodes[0] * dom.nodes[1] > SDC_GRID_MAX_NODES / dom.nodes[2])
        return PyErr_Format(RangeError, "a %zu x %zu x %zu grid has more than the %zu nodes sdc "
                            "accepts", dom.nodes[0], dom.nodes[1], dom.nodes[2],
                            (size_t)SDC_GRID_MAX_NODES);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.threads = resolve_threads(threads);
    if (strcmp(sign_s, "auto") == 0) o.sign = SDC_SDF_SIGN_AUTO;
    else if (strcmp(sign_s, "winding") == 0) o.sign = SDC_SDF_SIGN_WINDING;
    else if (strcmp(sign_s, "none") == 0) o.sign = SDC_SDF_SIGN_NONE;
    else return PyErr_Format(PyExc_ValueError, "sign must be 'auto', 'winding' or 'none' (got "
                             "'%s')", sign_s);
    if (normalize && !(margin >= 0 && margin < 0.5))
        return raise_msg(PyExc_ValueError, "margin must be in [0, 0.5)");
    sdc_mesh m;
    uint32_t *owned;
    if (mesh_view(vo, fo, &m, &owned, "mesh")) return NULL;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_mesh_validate(&m, &d);
    if (st) {
        free(owned);
        return raise_status(st, &d, "mesh", NULL);
    }
    sdc_sdf_transform xf = { 1.0, { 0, 0, 0 } };
    sdc_grid g = { 0 };
    sdc_sdf_stats s;
    memset(&s, 0, sizeof s);
    double t0, t1;
    Py_BEGIN_ALLOW_THREADS
    t0 = now_s();
    if (normalize) st = sdc_sdf_normalize(&m, margin, &xf, &d);
    if (!st) st = sdc_sdf_from_mesh(&m, &xf, &dom, &o, &g, &s, &d);
    t1 = now_s();
    Py_END_ALLOW_THREADS
    free(owned);
    if (st) return raise_status(st, &d, "sdf", NULL);
    PyObject *stats = PyDict_New();
    if (!stats) {
        sdc_grid_free(&g);
        return NULL;
    }
    if (SET_F(stats, "scale", xf.scale) || dict_set(stats, "translate", vec3(xf.translate)) ||
        dict_set(stats, "origin", vec3(g.origin)) || dict_set(stats, "spacing", vec3(g.spacing)) ||
        SET_I(stats, "normalized", normalize) || SET_I(stats, "closed", s.closed) ||
        SET_S(stats, "sign_used", sign_name(s.sign_used)) ||
        SET_SIZE(stats, "components", s.components) ||
        SET_SIZE(stats, "winding_evals", s.winding_evals) || SET_SIZE(stats, "inside", s.inside) ||
        SET_SIZE(stats, "checked", s.checked) || SET_SIZE(stats, "check_failed", s.check_failed) ||
        SET_I(stats, "fell_back", s.fell_back) || SET_F(stats, "time_s", t1 - t0)) {
        Py_DECREF(stats);
        sdc_grid_free(&g);
        return NULL;
    }
    PyObject *arr = grid_to_array(&g);
    if (!arr) {
        Py_DECREF(stats);
        return NULL;
    }
    PyObject *r = Py_BuildValue("(OO)", arr, stats);
    Py_DECREF(arr);
    Py_DECREF(stats);
    return r;
}

/* ---- eval ---------------------------------------------------------------------------------- */

static PyObject *si_dict(const sdc_si_result *s, int done)
{
    if (!done) Py_RETURN_NONE;
    return Py_BuildValue("{s:n,s:n,s:n,s:n,s:n}", "pairs", (Py_ssize_t)s->pairs, "triangles",
                         (Py_ssize_t)s->triangles, "degenerate", (Py_ssize_t)s->degenerate, "si",
                         (Py_ssize_t)s->si, "tested", (Py_ssize_t)s->tested);
}

static PyObject *angle_dict(const sdc_angle_stats *a)
{
    return Py_BuildValue("{s:n,s:n,s:(nnn),s:d}", "angles", (Py_ssize_t)a->angles, "skipped",
                         (Py_ssize_t)a->skipped, "below_10_20_30", (Py_ssize_t)a->below[0],
                         (Py_ssize_t)a->below[1], (Py_ssize_t)a->below[2], "min_deg", a->min_deg);
}

static PyObject *topo_dict(const sdc_mesh_topology *t)
{
    return Py_BuildValue("{s:n,s:n,s:n,s:n,s:n,s:n,s:n,s:L}", "edges", (Py_ssize_t)t->edges,
                         "boundary_edges", (Py_ssize_t)t->boundary_edges, "nonmanifold_edges",
                         (Py_ssize_t)t->nonmanifold_edges, "misoriented_edges",
                         (Py_ssize_t)t->misoriented_edges, "components",
                         (Py_ssize_t)t->components, "degenerate_triangles",
                         (Py_ssize_t)t->degenerate_triangles, "referenced_vertices",
                         (Py_ssize_t)t->referenced_vertices, "euler", (long long)t->euler);
}

PyDoc_STRVAR(eval_doc,
"_eval(pv, pf, gv, gf, samples, seed, threads, normalize, margin, f1_tau, edge_radius,\n"
"      edge_cos, lsdp_res, iou_res, skip) -> dict. Use sdc.eval.");

static PyObject *py_eval(PyObject *self, PyObject *args)
{
    PyObject *pv, *pf, *gv, *gf;
    Py_ssize_t samples;
    unsigned long long seed;
    int threads, lsdp_res, iou_res;
    unsigned int skip;
    const char *norm_s;
    double margin, f1_tau, edge_radius, edge_cos;
    if (!PyArg_ParseTuple(args, "OOOOnKisddddiiI", &pv, &pf, &gv, &gf, &samples, &seed, &threads,
                          &norm_s, &margin, &f1_tau, &edge_radius, &edge_cos, &lsdp_res, &iou_res,
                          &skip))
        return NULL;
    sdc_eval_options o;
    memset(&o, 0, sizeof o);
    if (samples < 1 || samples > 100000000)
        return raise_msg(PyExc_ValueError, "samples must be in 1..100000000");
    o.samples = (size_t)samples;
    o.seed = seed;
    o.threads = resolve_threads(threads);
    if (strcmp(norm_s, "none") == 0) o.normalize = SDC_EVAL_NORMALIZE_NONE;
    else if (strcmp(norm_s, "diag") == 0) o.normalize = SDC_EVAL_NORMALIZE_GT_DIAG;
    else if (strcmp(norm_s, "sdf") == 0) o.normalize = SDC_EVAL_NORMALIZE_GT_SDF;
    else return PyErr_Format(PyExc_ValueError, "normalize must be 'none', 'diag' or 'sdf' (got "
                             "'%s')", norm_s);
    double pos[4] = { margin, f1_tau, edge_radius, edge_cos };
    for (int i = 0; i < 4; i++)
        if (!isfinite(pos[i]) || pos[i] < 0)
            return raise_msg(PyExc_ValueError, "margin, f1_tau, edge_radius and edge_cos must be "
                             "finite and >= 0 (0: the default)");
    if (margin >= 0.5) return raise_msg(PyExc_ValueError, "margin must be in [0, 0.5)");
    if (lsdp_res < 0 || lsdp_res > 1024 || iou_res < 0 || iou_res > 1024)
        return raise_msg(PyExc_ValueError, "lsdp_res and iou_res must be in 0..1024 (0: 64)");
    o.margin = margin;
    o.f1_tau = f1_tau;
    o.edge_radius = edge_radius;
    o.edge_cos = edge_cos;
    o.lsdp_res = lsdp_res;
    o.iou_res = iou_res;
    o.skip = skip;
    sdc_mesh pm, gm;
    uint32_t *pown, *gown;
    if (mesh_view(pv, pf, &pm, &pown, "pred")) return NULL;
    if (mesh_view(gv, gf, &gm, &gown, "gt")) {
        free(pown);
        return NULL;
    }
    sdc_eval_result r;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    double t0, t1;
    Py_BEGIN_ALLOW_THREADS
    t0 = now_s();
    st = sdc_eval(&pm, &gm, &o, &r, &d);
    t1 = now_s();
    Py_END_ALLOW_THREADS
    free(pown);
    free(gown);
    if (st) return raise_status(st, &d, "eval", NULL);
    PyObject *out = PyDict_New();
    if (!out) return NULL;
    static const char *ecd_cases[] = { "ok", "no_gt_edges", "no_pred_edges" };
    if (SET_SIZE(out, "samples", r.samples) || SET_F(out, "cd", r.cd) ||
        SET_F(out, "cd_pred_to_gt", r.cd_pred_to_gt) || SET_F(out, "cd_gt_to_pred", r.cd_gt_to_pred) ||
        SET_F(out, "cd_squared", r.cd_squared) || SET_F(out, "nc", r.nc) ||
        SET_F(out, "precision", r.precision) || SET_F(out, "recall", r.recall) ||
        SET_F(out, "f1", r.f1) || SET_SIZE(out, "edge_pred", r.edge_pred) ||
        SET_SIZE(out, "edge_gt", r.edge_gt) ||
        SET_S(out, "ecd_case", ecd_cases[(unsigned)r.ecd_case < 3 ? r.ecd_case : 0]) ||
        SET_F(out, "ecd", r.ecd) || SET_F(out, "edge_precision", r.edge_precision) ||
        SET_F(out, "edge_recall", r.edge_recall) || SET_F(out, "edge_f1", r.edge_f1) ||
        SET_F(out, "edge_to_surface", r.edge_to_surface) ||
        SET_F(out, "p2s_pred_to_gt", r.p2s_pred_to_gt) ||
        SET_F(out, "p2s_gt_to_pred", r.p2s_gt_to_pred) || SET_F(out, "p2s", r.p2s) ||
        SET_F(out, "lsd_a", r.lsd_a) || SET_F(out, "lsd_p", r.lsd_p) ||
        SET_SIZE(out, "lsd_p_nodes", r.lsd_p_nodes) || SET_F(out, "iou", r.iou) ||
        SET_SIZE(out, "occupied_pred", r.occupied_pred) ||
        SET_SIZE(out, "occupied_gt", r.occupied_gt) ||
        SET_SIZE(out, "occupied_both", r.occupied_both) ||
        dict_set(out, "grid_lo", vec3(r.grid_lo)) || SET_F(out, "grid_cell", r.grid_cell) ||
        SET_F(out, "pred_scale", r.pred_scale) ||
        dict_set(out, "pred_translate", vec3(r.pred_translate)) ||
        SET_F(out, "gt_scale", r.gt_scale) ||
        dict_set(out, "gt_translate", vec3(r.gt_translate)) ||
        SET_SIZE(out, "pred_vertices", r.pred_vertices) ||
        SET_SIZE(out, "pred_triangles", r.pred_triangles) ||
        SET_SIZE(out, "gt_vertices", r.gt_vertices) ||
        SET_SIZE(out, "gt_triangles", r.gt_triangles) ||
        dict_set(out, "si_pred", si_dict(&r.si_pred, r.si_done)) ||
        dict_set(out, "si_gt", si_dict(&r.si_gt, r.si_gt_done)) ||
        dict_set(out, "angles_pred", angle_dict(&r.angles_pred)) ||
        dict_set(out, "angles_gt", angle_dict(&r.angles_gt)) ||
        dict_set(out, "topology_pred", topo_dict(&r.topo_pred)) ||
        dict_set(out, "topology_gt", topo_dict(&r.topo_gt)) || SET_F(out, "time_s", t1 - t0)) {
        Py_DECREF(out);
        return NULL;
    }
    return out;
}

/* ---- file I/O ------------------------------------------------------------------------------ */

PyDoc_STRVAR(read_grid_doc,
"_read_grid(path) -> (array, origin, spacing, has_geometry). Use sdc.read_grid.");

static PyObject *py_read_grid(PyObject *self, PyObject *args)
{
    PyObject *path_b;
    if (!PyArg_ParseTuple(args, "O&", PyUnicode_FSConverter, &path_b)) return NULL;
    sdc_grid g;
    if (read_path(path_b, &g, NULL)) return NULL;
    PyObject *arr = grid_to_array(&g);
    if (!arr) return NULL;
    return Py_BuildValue("(NNNi)", arr, vec3(g.origin), vec3(g.spacing), g.has_geometry);
}

PyDoc_STRVAR(write_grid_doc,
"_write_grid(path, volume, as_sdf) -> None (volume 3-D C-contiguous float32). Use\n"
"sdc.write_grid.");

static PyObject *py_write_grid(PyObject *self, PyObject *args)
{
    PyObject *path_b, *vol;
    int as_sdf;
    if (!PyArg_ParseTuple(args, "O&Op", PyUnicode_FSConverter, &path_b, &vol, &as_sdf))
        return NULL;
    PyArrayObject *arr;
    sdc_grid g;
    if (grid_view(vol, &arr, &g, "volume") || check_finite(&g, "volume", resolve_threads(0))) {
        Py_DECREF(path_b);
        return NULL;
    }
    const char *path = PyBytes_AS_STRING(path_b);
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    Py_BEGIN_ALLOW_THREADS
    st = as_sdf ? sdc_grid_write_sdf(&g, path, &d) : sdc_grid_write_npy(&g, path, &d);
    Py_END_ALLOW_THREADS
    if (st) raise_status(st, &d, NULL, path);
    Py_DECREF(path_b);
    if (st) return NULL;
    Py_RETURN_NONE;
}

PyDoc_STRVAR(read_mesh_doc, "_read_mesh(path) -> (verts, faces). Use sdc.read_mesh.");

static PyObject *py_read_mesh(PyObject *self, PyObject *args)
{
    PyObject *path_b;
    if (!PyArg_ParseTuple(args, "O&", PyUnicode_FSConverter, &path_b)) return NULL;
    sdc_mesh m = { 0 };
    if (read_path(path_b, NULL, &m)) return NULL;
    return mesh_to_arrays(&m);
}

PyDoc_STRVAR(write_mesh_doc,
"_write_mesh(path, verts, faces) -> None (verts float32 (V,3), faces (F,3) integers). Use\n"
"sdc.write_mesh.");

static PyObject *py_write_mesh(PyObject *self, PyObject *args)
{
    PyObject *path_b, *vo, *fo;
    if (!PyArg_ParseTuple(args, "O&OO", PyUnicode_FSConverter, &path_b, &vo, &fo)) return NULL;
    const char *path = PyBytes_AS_STRING(path_b);
    sdc_mesh m;
    uint32_t *owned;
    if (mesh_view(vo, fo, &m, &owned, "mesh")) {
        Py_DECREF(path_b);
        return NULL;
    }
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    if (sdc_mesh_format_from_path(path) == SDC_MESH_FORMAT_UNKNOWN) {
        free(owned);
        PyErr_Format(PyExc_ValueError, "cannot tell the mesh format of '%s' (use .obj, .ply, "
                     ".stl or .off)", path);
        Py_DECREF(path_b);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    st = sdc_mesh_write(&m, path, &d);
    Py_END_ALLOW_THREADS
    free(owned);
    if (st) raise_status(st, &d, st == SDC_ERR_IO ? NULL : "mesh", st == SDC_ERR_IO ? path : NULL);
    Py_DECREF(path_b);
    if (st) return NULL;
    Py_RETURN_NONE;
}

PyDoc_STRVAR(builtin_models_doc, "_builtin_models() -> tuple of the built-in model names.");

static PyObject *py_builtin_models(PyObject *self, PyObject *noargs)
{
    size_t n = sdc_nn_builtin_count();
    PyObject *t = PyTuple_New((Py_ssize_t)n);
    if (!t) return NULL;
    for (size_t i = 0; i < n; i++) {
        PyObject *s = PyUnicode_FromString(sdc_nn_builtin_name(i));
        if (!s) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, (Py_ssize_t)i, s);
    }
    return t;
}

/* ---- differentiable SDC vertices ----------------------------------------------------------
 * The training path of the learned mesher (sdc_sdc_frame, sdc/sdcmesh.h): the network's vertex
 * of every active cell at level 0, unclipped and without the gate or refinement, in world
 * coordinates v = origin + spacing * (cell + offset), and the backward of a loss L(v) to the
 * grid values through the network (sdc_nn_backward's dvalues). The connectivity (which cells
 * are active) is piecewise constant in the values and has no gradient; for the residual head
 * the QEF base is a constant of the grid (its gradient is not propagated, as in training). */

PyDoc_STRVAR(sdc_vertices_doc,
"_sdc_vertices(volume, origin, spacing, method, model, threads, grad) -> (verts, faces) when\n"
"grad is None, else dL/dvolume for grad = dL/dverts (float32 (V, 3)). Use\n"
"sdc.sdc_vertices / sdc.sdc_vertices_backward.");

static PyObject *py_sdc_vertices(PyObject *self, PyObject *args)
{
    PyObject *vol, *origin_o, *spacing_o, *model_o, *grad_o;
    const char *method;
    int threads;
    if (!PyArg_ParseTuple(args, "OOOsOiO", &vol, &origin_o, &spacing_o, &method, &model_o,
                          &threads, &grad_o))
        return NULL;
    PyArrayObject *arr;
    sdc_grid g;
    if (grid_view(vol, &arr, &g, "volume") || grid_frame(&g, origin_o, spacing_o)) return NULL;
    int is_ndc = strcmp(method, "ndc") == 0;
    if (!is_ndc && strcmp(method, "sdc") != 0)
        return PyErr_Format(PyExc_ValueError, "method must be 'sdc' or 'ndc' (got '%s')", method);
    int backward = grad_o != Py_None;
    if (backward && (!PyArray_Check(grad_o) || PyArray_TYPE((PyArrayObject *)grad_o) != NPY_FLOAT32 ||
                     PyArray_NDIM((PyArrayObject *)grad_o) != 2 ||
                     PyArray_DIM((PyArrayObject *)grad_o, 1) != 3 ||
                     !PyArray_ISCARRAY_RO((PyArrayObject *)grad_o)))
        return raise_msg(PyExc_TypeError, "grad must be a C-contiguous float32 (V, 3) array");
    threads = resolve_threads(threads);
    sdc_nn_model model = { 0 };
    if (load_model(model_o, is_ndc ? "ndc-default" : "sdc-default", &model)) return NULL;
    sdc_sdc_frame f;
    sdc_nn_ws ws;
    sdc_mesh m = { 0 };
    memset(&f, 0, sizeof f);
    memset(&ws, 0, sizeof ws);
    sdc_status st;
    PyArrayObject *dv = NULL;
    float *world = NULL;
    if (backward) {
        npy_intp dims[3] = { (npy_intp)g.nx, (npy_intp)g.ny, (npy_intp)g.nz };
        dv = (PyArrayObject *)PyArray_ZEROS(3, dims, NPY_FLOAT32, 0);
        if (!dv) goto fail;
    }
    size_t n = 0;
    int grad_mismatch = 0;
    Py_BEGIN_ALLOW_THREADS
    st = backward ? sdc_nn_model_alloc_train(&model) : SDC_OK;
    if (!st) st = sdc_sdc_frame_build(&f, &model, &g, backward, threads);
    if (!st) st = sdc_nn_ws_init(&ws, &model, &f.plan, backward);
    if (!st) st = sdc_sdc_frame_forward(&f, &model, &ws, &g, threads);
    n = f.dual.ncells;
    if (!st && !backward) {
        /* v = origin + spacing * cell, in double, unclipped (the function differentiated) */
        world = malloc((n ? n : 1) * 3 * sizeof *world);
        if (!world) st = SDC_ERR_NOMEM;
        for (size_t t = 0; !st && t < 3 * n; t++)
            world[t] = (float)(g.origin[t % 3] + g.spacing[t % 3] * (double)f.verts[t]);
        if (!st) st = sdc_dual_to_mesh(&f.dual, world, &m);
    } else if (!st) {
        if ((size_t)PyArray_DIM((PyArrayObject *)grad_o, 0) != n) {
            grad_mismatch = 1;
        } else if (n) {
            /* dL/dcell = dL/dv * spacing; the residual head's sigmoid; then the network. */
            const float *gw = (const float *)PyArray_DATA((PyArrayObject *)grad_o);
            for (size_t t = 0; t < 3 * n; t++)
                f.grad[t] = (float)((double)gw[t] * g.spacing[t % 3]);
            if (model.cfg.head == SDC_NN_HEAD_RESIDUAL)
                sdc_sdc_residual_backward(f.offsets, f.grad, model.cfg.head_scale, n, f.grad);
            st = sdc_nn_backward(&model, &f.plan, &ws, &g, f.scale, f.grad,
                                 (float *)PyArray_DATA(dv), threads);
        }
    }
    Py_END_ALLOW_THREADS
    free(world);
    sdc_nn_ws_free(&ws);
    sdc_sdc_frame_free(&f);
    sdc_nn_model_free(&model);
    if (grad_mismatch) {
        PyErr_Format(PyExc_ValueError, "grad has %zd rows but the grid has %zu SDC vertices "
                     "(sdc.sdc_vertices of the same volume)",
                     (Py_ssize_t)PyArray_DIM((PyArrayObject *)grad_o, 0), n);
        Py_XDECREF(dv);
        return NULL;
    }
    if (st) {
        sdc_mesh_free(&m);
        Py_XDECREF(dv);
        if (st != SDC_ERR_NUMERIC || !check_finite(&g, "volume", threads))
            raise_status(st, NULL, "sdc vertices", NULL);
        return NULL;
    }
    if (backward) return (PyObject *)dv;
    return mesh_to_arrays(&m);
fail:
    sdc_nn_model_free(&model);
    return NULL;
}

/* ---- nearest triangles (the distance loss of sdc.torch) ------------------------------------
 * For the distance-to-mesh loss L_SDR = mean_g (|f(g)| - d(g, M))^2 (python/sdc/torch.py), the
 * only part that is not a few array operations is finding, for every query point, the nearest
 * triangle of M: the library's BVH (sdc/geom.h) in double, exact, the lowest triangle index
 * among exact ties. With the nearest triangle T and the barycentric coordinates b of the closest
 * point fixed, d = |g - sum_i b_i v_i| has the exact gradient b_i (c - g) / d (envelope theorem;
 * docs/sdc-losses.md), which the Python side applies. */

PyDoc_STRVAR(nearest_doc,
"_nearest(verts, faces, points, threads) -> (tri, bary, closest, dist2)\n\n"
"verts: C-contiguous float64 (V, 3); faces: C-contiguous int64 (F, 3), F >= 1; points:\n"
"C-contiguous float64 (N, 3). For each point the nearest triangle (int64 (N,), an index of\n"
"faces), the barycentric coordinates (float64 (N, 3), weights of the triangle's 3 vertices in\n"
"faces order) and the position (float64 (N, 3)) of its closest point, and the squared distance\n"
"(float64 (N,)). Exact (the library's BVH); the same for any thread count.");

static int f64_rows3(PyObject *o, const char *name)
{
    if (!PyArray_Check(o) || PyArray_TYPE((PyArrayObject *)o) != NPY_FLOAT64 ||
        PyArray_NDIM((PyArrayObject *)o) != 2 || PyArray_DIM((PyArrayObject *)o, 1) != 3 ||
        !PyArray_ISCARRAY_RO((PyArrayObject *)o)) {
        PyErr_Format(PyExc_TypeError, "%s must be a C-contiguous float64 (N, 3) array", name);
        return -1;
    }
    return 0;
}

static PyObject *py_nearest(PyObject *self, PyObject *args)
{
    PyObject *vo, *fo, *po;
    int threads;
    if (!PyArg_ParseTuple(args, "OOOi", &vo, &fo, &po, &threads)) return NULL;
    if (f64_rows3(vo, "verts") || f64_rows3(po, "points")) return NULL;
    if (!PyArray_Check(fo) || PyArray_TYPE((PyArrayObject *)fo) != NPY_INT64 ||
        PyArray_NDIM((PyArrayObject *)fo) != 2 || PyArray_DIM((PyArrayObject *)fo, 1) != 3 ||
        !PyArray_ISCARRAY_RO((PyArrayObject *)fo))
        return raise_msg(PyExc_TypeError, "faces must be a C-contiguous int64 (F, 3) array");
    size_t nv = (size_t)PyArray_DIM((PyArrayObject *)vo, 0);
    size_t nt = (size_t)PyArray_DIM((PyArrayObject *)fo, 0);
    size_t nq = (size_t)PyArray_DIM((PyArrayObject *)po, 0);
    if (nt == 0) return raise_msg(PyExc_ValueError, "faces is empty: no nearest triangle");
    if (nv > UINT32_MAX || nt >= UINT32_MAX)
        return raise_msg(RangeError, "more than 2^32-1 vertices or triangles");
    const int64_t *fs = (const int64_t *)PyArray_DATA((PyArrayObject *)fo);
    const double *vs = (const double *)PyArray_DATA((PyArrayObject *)vo);
    const double *ps = (const double *)PyArray_DATA((PyArrayObject *)po);
    for (size_t i = 0; i < 3 * nv; i++)
        if (!isfinite(vs[i]))
            return PyErr_Format(NumericError, "verts[%zu, %zu] is not finite", i / 3, i % 3);
    for (size_t i = 0; i < 3 * nq; i++)
        if (!isfinite(ps[i]))
            return PyErr_Format(NumericError, "points[%zu, %zu] is not finite", i / 3, i % 3);
    uint32_t *tris = malloc(3 * nt * sizeof *tris);
    if (!tris) return PyErr_NoMemory();
    for (size_t i = 0; i < 3 * nt; i++) {
        if (fs[i] < 0 || (uint64_t)fs[i] >= nv) {
            PyErr_Format(InvalidError, "faces[%zu, %zu] = %lld is not a vertex index (%zu "
                         "vertices)", i / 3, i % 3, (long long)fs[i], nv);
            free(tris);
            return NULL;
        }
        tris[i] = (uint32_t)fs[i];
    }
    npy_intp d1[1] = { (npy_intp)nq }, d3[2] = { (npy_intp)nq, 3 };
    PyArrayObject *tri_a = (PyArrayObject *)PyArray_SimpleNew(1, d1, NPY_INT64);
    PyArrayObject *bary_a = (PyArrayObject *)PyArray_SimpleNew(2, d3, NPY_FLOAT64);
    PyArrayObject *cl_a = (PyArrayObject *)PyArray_SimpleNew(2, d3, NPY_FLOAT64);
    PyArrayObject *d2_a = (PyArrayObject *)PyArray_SimpleNew(1, d1, NPY_FLOAT64);
    if (!tri_a || !bary_a || !cl_a || !d2_a) {
        free(tris);
        Py_XDECREF(tri_a);
        Py_XDECREF(bary_a);
        Py_XDECREF(cl_a);
        Py_XDECREF(d2_a);
        return NULL;
    }
    int64_t *tri = (int64_t *)PyArray_DATA(tri_a);
    double *bary = (double *)PyArray_DATA(bary_a), *cl = (double *)PyArray_DATA(cl_a);
    double *d2 = (double *)PyArray_DATA(d2_a);
    threads = resolve_threads(threads);
    sdc_bvh bvh;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    int missed = 0;
    Py_BEGIN_ALLOW_THREADS
    st = sdc_bvh_build(&bvh, vs, nv, tris, nt, NULL, &d);
    if (!st) {
        /* Chunks of consecutive queries reuse the previous hit as the hint (neighbouring
         * nodes share nearest triangles); the result does not depend on the hint. */
        long long nchunk = (long long)((nq + 255) / 256);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4) reduction(| : missed)
        for (long long c = 0; c < nchunk; c++) {
            uint32_t hint = SDC_BVH_NO_HINT;
            size_t e = (size_t)c * 256 + 256 < nq ? (size_t)c * 256 + 256 : nq;
            for (size_t q = (size_t)c * 256; q < e; q++) {
                sdc_bvh_hit h;
                if (!sdc_bvh_nearest(&bvh, ps + 3 * q, INFINITY, hint, &h)) {
                    missed = 1;
                    continue;
                }
                hint = h.slot;
                tri[q] = (int64_t)h.tri;
                d2[q] = h.closest.dist2;
                for (int a = 0; a < 3; a++) {
                    bary[3 * q + a] = h.closest.bary[a];
                    cl[3 * q + a] = h.closest.point[a];
                }
            }
        }
        sdc_bvh_free(&bvh);
    }
    Py_END_ALLOW_THREADS
    free(tris);
    if (st || missed) {
        Py_DECREF(tri_a);
        Py_DECREF(bary_a);
        Py_DECREF(cl_a);
        Py_DECREF(d2_a);
        if (st) return raise_status(st, &d, "nearest triangles", NULL);
        return raise_msg(NumericError, "nearest triangles: a query found no triangle");
    }
    PyObject *r = PyTuple_Pack(4, tri_a, bary_a, cl_a, d2_a);
    Py_DECREF(tri_a);
    Py_DECREF(bary_a);
    Py_DECREF(cl_a);
    Py_DECREF(d2_a);
    return r;
}

/* ---- the SDC training losses (sdc/loss.h) ----------------------------------------------------
 * sdc_loss_eval over the dual connectivity of the volume at level 0 (input = target = the
 * volume: no noise), with per-cell vertices in world coordinates (sdc.sdc_vertices' order) and
 * dL/dverts back in world coordinates: the library's own L_D, against which the tests check
 * sdc.torch's distance loss. */

PyDoc_STRVAR(loss_eval_doc,
"_loss_eval(volume, verts, origin, spacing, band, alpha, threads) -> (terms, grad)\n\n"
"volume: 3-D C-contiguous float32; verts: C-contiguous float32 (V, 3) world coordinates, one\n"
"per active cell of the volume at level 0 (sdc.sdc_vertices' order). terms: the dict of\n"
"sdc_loss_terms (cell units); grad: dL/dverts, float32 (V, 3), world coordinates.");

static PyObject *py_loss_eval(PyObject *self, PyObject *args)
{
    PyObject *vol, *vo, *origin_o, *spacing_o;
    double band, alpha;
    int threads;
    if (!PyArg_ParseTuple(args, "OOOOddi", &vol, &vo, &origin_o, &spacing_o, &band, &alpha,
                          &threads))
        return NULL;
    PyArrayObject *arr;
    sdc_grid g;
    if (grid_view(vol, &arr, &g, "volume") || grid_frame(&g, origin_o, spacing_o)) return NULL;
    if (!PyArray_Check(vo) || PyArray_TYPE((PyArrayObject *)vo) != NPY_FLOAT32 ||
        PyArray_NDIM((PyArrayObject *)vo) != 2 || PyArray_DIM((PyArrayObject *)vo, 1) != 3 ||
        !PyArray_ISCARRAY_RO((PyArrayObject *)vo))
        return raise_msg(PyExc_TypeError, "verts must be a C-contiguous float32 (V, 3) array");
    size_t nv = (size_t)PyArray_DIM((PyArrayObject *)vo, 0);
    threads = resolve_threads(threads);
    sdc_dual dual;
    memset(&dual, 0, sizeof dual);
    sdc_status st;
    Py_BEGIN_ALLOW_THREADS
    st = sdc_dual_build(&g, 0.0f, threads, &dual);
    Py_END_ALLOW_THREADS
    if (st) {
        if (st != SDC_ERR_NUMERIC || !check_finite(&g, "volume", threads))
            raise_status(st, NULL, "dual connectivity", NULL);
        return NULL;
    }
    if (dual.ncells != nv) {
        PyErr_Format(PyExc_ValueError, "verts has %zu rows but the volume has %zu active cells",
                     nv, dual.ncells);
        sdc_dual_free(&dual);
        return NULL;
    }
    npy_intp dims[2] = { (npy_intp)nv, 3 };
    PyArrayObject *ga = (PyArrayObject *)PyArray_ZEROS(2, dims, NPY_FLOAT32, 0);
    float *cell = malloc((nv ? nv : 1) * 3 * sizeof *cell);
    if (!ga || !cell) {
        Py_XDECREF(ga);
        free(cell);
        sdc_dual_free(&dual);
        return PyErr_NoMemory();
    }
    float *grad = (float *)PyArray_DATA(ga);
    sdc_loss_options opt;
    sdc_loss_options_default(&opt);
    opt.band = band;
    opt.alpha_normal = alpha;
    opt.threads = threads;
    sdc_loss_terms t;
    Py_BEGIN_ALLOW_THREADS
    sdc_loss_world_to_cell(&g, (const float *)PyArray_DATA((PyArrayObject *)vo), nv, cell);
    st = sdc_loss_eval(&g, &g, &dual, cell, &opt, &t, grad);
    /* v_cell = (v - origin) / spacing: dL/dv = dL/dv_cell / spacing */
    for (size_t i = 0; !st && i < 3 * nv; i++)
        grad[i] = (float)((double)grad[i] / g.spacing[i % 3]);
    Py_END_ALLOW_THREADS
    free(cell);
    sdc_dual_free(&dual);
    if (st) {
        Py_DECREF(ga);
        return raise_status(st, NULL, "sdc losses", NULL);
    }
    PyObject *terms = PyDict_New();
    if (!terms || SET_F(terms, "dist", t.dist) || SET_F(terms, "normal", t.normal) ||
        SET_F(terms, "total", t.total) || SET_F(terms, "alpha", t.alpha) ||
        SET_SIZE(terms, "band_nodes", t.band_nodes) ||
        SET_SIZE(terms, "normal_edges", t.normal_edges) ||
        SET_F(terms, "dist_max", t.dist_max) || SET_F(terms, "search_radius", t.search_radius)) {
        Py_XDECREF(terms);
        Py_DECREF(ga);
        return NULL;
    }
    PyObject *r = PyTuple_Pack(2, terms, ga);
    Py_DECREF(terms);
    Py_DECREF(ga);
    return r;
}

/* ---- SSIM (sdc/image.h) ------------------------------------------------------------------ */

PyDoc_STRVAR(ssim_doc,
"_ssim(a, b, data_range, threads) -> float\n\n"
"a, b: C-contiguous float32 (H, W) arrays of the same shape, H and W >= 11. Wang et al.'s\n"
"SSIM (11x11 Gaussian window, sigma 1.5, K1 0.01, K2 0.03), mean over the valid windows.");

static PyObject *py_ssim(PyObject *self, PyObject *args)
{
    PyObject *ao, *bo;
    double L;
    int threads;
    if (!PyArg_ParseTuple(args, "OOdi", &ao, &bo, &L, &threads)) return NULL;
    for (int k = 0; k < 2; k++) {
        PyObject *o = k ? bo : ao;
        if (!PyArray_Check(o) || PyArray_TYPE((PyArrayObject *)o) != NPY_FLOAT32 ||
            PyArray_NDIM((PyArrayObject *)o) != 2 || !PyArray_ISCARRAY_RO((PyArrayObject *)o))
            return raise_msg(PyExc_TypeError, "images must be C-contiguous float32 2-D arrays");
    }
    npy_intp *da = PyArray_DIMS((PyArrayObject *)ao), *db = PyArray_DIMS((PyArrayObject *)bo);
    if (da[0] != db[0] || da[1] != db[1])
        return raise_msg(PyExc_ValueError, "the two images differ in shape");
    if (da[0] < SDC_SSIM_WINDOW || da[1] < SDC_SSIM_WINDOW)
        return raise_msg(PyExc_ValueError, "SSIM needs images of at least 11 x 11 pixels");
    if (da[0] > (1 << 30) || da[1] > (1 << 30) || (double)da[0] * (double)da[1] > 2147483648.0)
        return raise_msg(RangeError, "image too large");
    if (!(L > 0) || !isfinite(L)) return raise_msg(PyExc_ValueError, "data_range must be positive");
    double out = 0;
    sdc_status st;
    Py_BEGIN_ALLOW_THREADS
    st = sdc_ssim((const float *)PyArray_DATA((PyArrayObject *)ao),
                  (const float *)PyArray_DATA((PyArrayObject *)bo), (int)da[1], (int)da[0], L,
                  resolve_threads(threads), &out);
    Py_END_ALLOW_THREADS
    if (st == SDC_ERR_INVALID) return raise_msg(PyExc_ValueError, "an image value is not finite");
    if (st) return raise_status(st, NULL, "ssim", NULL);
    return PyFloat_FromDouble(out);
}

/* ---- module -------------------------------------------------------------------------------- */

static PyMethodDef methods[] = {
    { "_mesh", py_mesh, METH_VARARGS, mesh_doc },
    { "_sdf", py_sdf, METH_VARARGS, sdf_doc },
    { "_eval", py_eval, METH_VARARGS, eval_doc },
    { "_read_grid", py_read_grid, METH_VARARGS, read_grid_doc },
    { "_write_grid", py_write_grid, METH_VARARGS, write_grid_doc },
    { "_read_mesh", py_read_mesh, METH_VARARGS, read_mesh_doc },
    { "_write_mesh", py_write_mesh, METH_VARARGS, write_mesh_doc },
    { "_builtin_models", py_builtin_models, METH_NOARGS, builtin_models_doc },
    { "_sdc_vertices", py_sdc_vertices, METH_VARARGS, sdc_vertices_doc },
    { "_nearest", py_nearest, METH_VARARGS, nearest_doc },
    { "_loss_eval", py_loss_eval, METH_VARARGS, loss_eval_doc },
    { "_ssim", py_ssim, METH_VARARGS, ssim_doc },
    { NULL, NULL, 0, NULL }
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "sdc._sdc",
    "The C extension under the sdc package (signed distance grids to triangle meshes).", -1,
    methods, NULL, NULL, NULL, NULL
};

/* The exception classes are defined in Python (sdc/_errors.py: docstrings, and a FileError
 * whose str() is its message even with filename set); the module holds references. */
static int get_exc(PyObject *errors, PyObject **slot, const char *name)
{
    *slot = PyObject_GetAttrString(errors, name);
    return *slot ? 0 : -1;
}

PyMODINIT_FUNC PyInit__sdc(void)
{
    import_array();
    PyObject *errors = PyImport_ImportModule("sdc._errors");
    if (!errors) return NULL;
    int bad = get_exc(errors, &Error, "Error") || get_exc(errors, &InvalidError, "InvalidError") ||
              get_exc(errors, &FormatError, "FormatError") ||
              get_exc(errors, &NumericError, "NumericError") ||
              get_exc(errors, &UnsupportedError, "UnsupportedError") ||
              get_exc(errors, &RangeError, "RangeError") ||
              get_exc(errors, &FileError, "FileError") ||
              get_exc(errors, &NoMemoryError, "NoMemoryError");
    Py_DECREF(errors);
    if (bad) return NULL;
    PyObject *mod = PyModule_Create(&module);
    if (!mod) return NULL;
    if (PyModule_AddIntConstant(mod, "SKIP_SI", SDC_EVAL_SKIP_SI) ||
        PyModule_AddIntConstant(mod, "SKIP_GT_SI", SDC_EVAL_SKIP_GT_SI) ||
        PyModule_AddIntConstant(mod, "SKIP_IOU", SDC_EVAL_SKIP_IOU) ||
        PyModule_AddIntConstant(mod, "SKIP_LSDP", SDC_EVAL_SKIP_LSDP) ||
        PyModule_AddIntConstant(mod, "REFINE_DEFAULT_ITERS", SDC_REFINE_DEFAULT_ITERS) ||
        PyModule_AddObject(mod, "MAX_NODES", PyLong_FromSize_t(SDC_GRID_MAX_NODES)) ||
        PyModule_AddStringConstant(mod, "LIB_VERSION", "0.1.0")) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
