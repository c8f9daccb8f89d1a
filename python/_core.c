/* penumbra._core: the CPython binding of penumbra.h, and nothing else of
 * the library. The Python layer (python/penumbra/__init__.py) shapes arrays
 * and checks arguments; this module moves flat float32 buffers in and out.
 *
 * - Inputs are any C-contiguous buffer of float32 (uint32 for faces): a
 *   NumPy array of that dtype is read in place, without a copy.
 * - Outputs are fresh bytearrays the library writes into; NumPy wraps them
 *   without a copy (numpy.frombuffer).
 * - Every call that renders or commits releases the GIL; renders run on a
 *   thread of their own so that Ctrl-C (any signal handler's exception)
 *   cancels them at their next progress report (a few hundred per render).
 *   A Scene may be
 *   used from several Python threads: its lock serialises them (penumbra.h
 *   allows one thread at a time per context), while distinct scenes, each
 *   with its own context, render concurrently.
 * - A failing call raises: ValueError (invalid argument), SceneError (a
 *   ValueError: parse and scene errors, whose message has file:line:column),
 *   OSError (I/O), MemoryError, and Error (a RuntimeError) otherwise. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <pythread.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "penumbra/penumbra.h"

static PyObject *Error, *SceneError, *CancelledError;

/* ---- errors ------------------------------------------------------------- */

/* Raises the exception of status st with message msg; returns NULL. */
static PyObject *raise_status(pn_status st, const char *msg)
{
    PyObject *type = Error;
    switch (st) {
    case PN_ERROR_INVALID_ARGUMENT: type = PyExc_ValueError; break;
    case PN_ERROR_IO: type = PyExc_OSError; break;
    case PN_ERROR_PARSE:
    case PN_ERROR_SCENE:
    case PN_ERROR_UNSUPPORTED: type = SceneError; break;
    case PN_ERROR_OUT_OF_MEMORY: type = PyExc_MemoryError; break;
    case PN_ERROR_CANCELLED: type = CancelledError; break;
    case PN_OK:
    case PN_ERROR_INTERNAL: break;
    }
    if (!PyErr_Occurred()) PyErr_Format(type, "%s", msg && msg[0] ? msg : pn_status_string(st));
    return NULL;
}

/* ---- buffers -------------------------------------------------------------- */

/* Takes a C-contiguous buffer of `count` items of format `fmt` ("f" float32,
 * "I" uint32) from obj; the caller releases it with PyBuffer_Release. */
static int get_buffer(PyObject *obj, Py_buffer *view, const char *fmt, Py_ssize_t count, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous array of %s", what,
                     fmt[0] == 'f' ? "float32" : "uint32");
        return -1;
    }
    const char *f = view->format ? view->format : "B";
    if (f[0] == '<' || f[0] == '=' || f[0] == '@') ++f;
    bool ok_fmt = fmt[0] == 'f' ? strcmp(f, "f") == 0
                                : (strcmp(f, "I") == 0 || (strcmp(f, "L") == 0 && view->itemsize == 4));
    if (!ok_fmt || view->itemsize != 4) {
        PyErr_Format(PyExc_ValueError, "%s must hold %s values, not format '%s'", what,
                     fmt[0] == 'f' ? "float32" : "uint32", view->format ? view->format : "B");
        PyBuffer_Release(view);
        return -1;
    }
    if (count >= 0 && view->len != count * 4) {
        PyErr_Format(PyExc_ValueError, "%s must hold %zd values, not %zd", what, count, view->len / 4);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* A bytearray of n float32 values (zeroed). */
static PyObject *new_floats(size_t n)
{
    if (n > (size_t)PY_SSIZE_T_MAX / 4) return PyErr_NoMemory();
    PyObject *b = PyByteArray_FromStringAndSize(NULL, (Py_ssize_t)(n * 4));
    if (b && n) memset(PyByteArray_AS_STRING(b), 0, n * 4);
    return b;
}

/* ---- the Scene type ------------------------------------------------------- */

typedef struct {
    PyObject_HEAD
    pn_context *ctx;
    pn_scene *scene;
    PyThread_type_lock lock;
    PyObject *progress; /* callable(phase, fraction) or NULL */
    PyObject *comm;     /* callable(send, counts) -> bytes-like, the group's allgatherv, or NULL */
    uint32_t comm_size; /* the group's ranks */
    unsigned long callback_thread; /* the thread running the progress callback, or 0 */
    volatile int cancel;           /* set when the calling thread got a signal (Ctrl-C) */
} SceneObject;

static PyTypeObject SceneType;

/* Takes the scene's lock, waiting without the GIL. */
static void scene_lock(SceneObject *s)
{
    if (PyThread_acquire_lock(s->lock, NOWAIT_LOCK)) return;
    Py_BEGIN_ALLOW_THREADS
    PyThread_acquire_lock(s->lock, WAIT_LOCK);
    Py_END_ALLOW_THREADS
}

static void scene_unlock(SceneObject *s) { PyThread_release_lock(s->lock); }

static int scene_check(SceneObject *s)
{
    if (!s->scene) {
        PyErr_SetString(PyExc_ValueError, "the scene was not loaded");
        return -1;
    }
    return 0;
}

/* The progress callback of every render: stops it once the calling thread
 * has a signal pending, else calls the Python callable (if any) with the
 * GIL held; an exception in it, or a true return value, cancels the render. */
static int progress_trampoline(void *user, const char *phase, double fraction)
{
    SceneObject *s = user;
    if (s->cancel) return 1;
    if (!s->progress) return 0;
    PyGILState_STATE g = PyGILState_Ensure();
    int stop = 0;
    if (s->progress && !PyErr_Occurred()) {
        s->callback_thread = PyThread_get_thread_ident();
        PyObject *r = PyObject_CallFunction(s->progress, "sd", phase, fraction);
        s->callback_thread = 0;
        if (!r) stop = 1;
        else {
            stop = PyObject_IsTrue(r) == 1;
            Py_DECREF(r);
        }
    }
    PyGILState_Release(g);
    return stop;
}

/* The library's pn_comm allgatherv, from the render's thread: calls the
 * Python callable comm(send: bytes, counts: [int]) with the GIL held, which
 * must return every rank's bytes concatenated in rank order (what mpi4py's
 * Allgatherv fills; penumbra/__init__.py makes the callable). An exception
 * or a result of the wrong size fails the render (PN_ERROR_IO); the
 * exception is printed, since the render's error carries no Python object. */
static int comm_trampoline(void *user, const void *send, size_t bytes, void *recv, const size_t *counts)
{
    SceneObject *s = user;
    PyGILState_STATE g = PyGILState_Ensure();
    int bad = 1;
    size_t total = 0;
    uint32_t size = s->comm_size;
    PyObject *list = NULL, *sb = NULL, *r = NULL;
    if (s->comm && size > 0 && (list = PyList_New((Py_ssize_t)size)) != NULL) {
        for (uint32_t k = 0; k < size; ++k) {
            total += counts[k];
            PyList_SET_ITEM(list, (Py_ssize_t)k, PyLong_FromSize_t(counts[k]));
        }
        sb = PyBytes_FromStringAndSize((const char *)send, (Py_ssize_t)bytes);
        if (sb) r = PyObject_CallFunctionObjArgs(s->comm, sb, list, NULL);
        Py_buffer v;
        if (r && PyObject_GetBuffer(r, &v, PyBUF_SIMPLE) == 0) {
            if ((size_t)v.len == total) {
                if (total) memcpy(recv, v.buf, total);
                bad = 0;
            } else {
                PyErr_Format(PyExc_ValueError, "the group's allgatherv returned %zd bytes, expected %zu", v.len, total);
            }
            PyBuffer_Release(&v);
        }
    }
    if (PyErr_Occurred()) PyErr_Print();
    Py_XDECREF(r);
    Py_XDECREF(sb);
    Py_XDECREF(list);
    PyGILState_Release(g);
    return bad;
}

static void Scene_dealloc(SceneObject *s)
{
    pn_scene_destroy(s->scene);
    pn_context_destroy(s->ctx);
    if (s->lock) PyThread_free_lock(s->lock);
    Py_XDECREF(s->progress);
    Py_XDECREF(s->comm);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

/* A new Scene object with a context of `threads` threads (no scene yet). */
static SceneObject *scene_new(int threads)
{
    SceneObject *s = PyObject_New(SceneObject, &SceneType);
    if (!s) return NULL;
    s->ctx = NULL;
    s->scene = NULL;
    s->progress = NULL;
    s->comm = NULL;
    s->comm_size = 0;
    s->callback_thread = 0;
    s->cancel = 0;
    s->lock = PyThread_allocate_lock();
    if (!s->lock || pn_context_create(threads, &s->ctx) != PN_OK) {
        Py_DECREF(s);
        return (SceneObject *)PyErr_NoMemory();
    }
    return s;
}

/* Converts a list of (name, value) string pairs into defines (borrowing
 * the strings from the list, which the caller keeps alive). */
static int get_defines(PyObject *list, pn_define **out, size_t *count)
{
    *out = NULL;
    *count = 0;
    if (list == Py_None) return 0;
    if (!PyList_Check(list)) {
        PyErr_SetString(PyExc_TypeError, "defines must be a list of (name, value) pairs");
        return -1;
    }
    Py_ssize_t n = PyList_GET_SIZE(list);
    if (n == 0) return 0;
    pn_define *d = PyMem_Calloc((size_t)n, sizeof *d);
    if (!d) return PyErr_NoMemory(), -1;
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject *item = PyList_GET_ITEM(list, i);
        if (!PyTuple_Check(item) || PyTuple_GET_SIZE(item) != 2 || !(d[i].name = PyUnicode_AsUTF8(PyTuple_GET_ITEM(item, 0))) ||
            !(d[i].value = PyUnicode_AsUTF8(PyTuple_GET_ITEM(item, 1)))) {
            PyMem_Free(d);
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "defines must be (str, str) pairs");
            return -1;
        }
    }
    *out = d;
    *count = (size_t)n;
    return 0;
}

enum load_kind { LOAD_FILE, LOAD_STRING, LOAD_BUILTIN };

/* The three loaders: the text (path, XML or name), base_dir, defines, threads,
 * the texture budget in MiB (0: the library's default). */
static PyObject *load(enum load_kind kind, PyObject *args)
{
    const char *text, *base_dir = NULL;
    PyObject *defs = Py_None;
    int threads = 0;
    unsigned long long texture_mib = 0;
    int strict = 0;
    if (!PyArg_ParseTuple(args, "s|zOiKp", &text, &base_dir, &defs, &threads, &texture_mib, &strict)) return NULL;
    if (texture_mib > (1ull << 24)) {
        PyErr_SetString(PyExc_ValueError, "texture_budget must be in [1, 16777216] MiB");
        return NULL;
    }
    pn_define *d;
    size_t nd;
    if (get_defines(defs, &d, &nd) != 0) return NULL;
    SceneObject *s = scene_new(threads);
    if (!s) {
        PyMem_Free(d);
        return NULL;
    }
    pn_context_set_texture_budget(s->ctx, (uint64_t)texture_mib << 20);
    pn_context_set_strict(s->ctx, strict);
    pn_status st = PN_OK;
    Py_BEGIN_ALLOW_THREADS
    switch (kind) {
    case LOAD_FILE: st = pn_scene_load_file(s->ctx, text, d, nd, &s->scene); break;
    case LOAD_STRING: st = pn_scene_load_string(s->ctx, text, base_dir, d, nd, &s->scene); break;
    case LOAD_BUILTIN: st = pn_scene_load_builtin(s->ctx, text, &s->scene); break;
    }
    Py_END_ALLOW_THREADS
    PyMem_Free(d);
    if (st != PN_OK) {
        raise_status(st, pn_context_message(s->ctx));
        Py_DECREF(s);
        return NULL;
    }
    return (PyObject *)s;
}

static PyObject *mod_load_file(PyObject *self, PyObject *args) { (void)self; return load(LOAD_FILE, args); }
static PyObject *mod_load_string(PyObject *self, PyObject *args) { (void)self; return load(LOAD_STRING, args); }
static PyObject *mod_load_builtin(PyObject *self, PyObject *args) { (void)self; return load(LOAD_BUILTIN, args); }

static PyObject *info_locked(SceneObject *s, PyObject *unused)
{
    (void)unused;
    if (scene_check(s)) return NULL;
    pn_scene_info in;
    if (pn_scene_get_info(s->scene, &in) != PN_OK) return raise_status(PN_ERROR_INTERNAL, "no scene info");
    return Py_BuildValue("{s:I,s:I,s:I,s:K,s:I,s:I,s:I,s:I,s:K,s:s,s:i,s:i,s:I,s:I}", "width", in.width, "height", in.height,
                         "spp", in.spp, "seed", (unsigned long long)in.seed, "shape_count", in.shape_count,
                         "bsdf_count", in.bsdf_count, "emitter_count", in.emitter_count, "texture_count",
                         in.texture_count, "triangle_count", (unsigned long long)in.triangle_count, "integrator",
                         in.integrator, "max_depth", in.max_depth, "threads", pn_context_threads(s->ctx),
                         "sensor_count", in.sensor_count, "sensor", in.sensor);
}

/* A list of (key, size, kind) for every parameter. */
static PyObject *params_locked(SceneObject *s, PyObject *unused)
{
    (void)unused;
    if (scene_check(s)) return NULL;
    uint32_t n = pn_scene_param_count(s->scene);
    PyObject *list = PyList_New(n);
    for (uint32_t i = 0; list && i < n; ++i) {
        pn_param_info pi;
        if (pn_scene_param_info(s->scene, i, &pi) != PN_OK) {
            Py_DECREF(list);
            return raise_status(PN_ERROR_INTERNAL, pn_context_message(s->ctx));
        }
        PyObject *t = Py_BuildValue("(sIs)", pi.key, pi.size, pi.kind);
        if (!t) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, i, t);
    }
    return list;
}

/* The index of a key (KeyError when the scene has none). */
static int find_param(SceneObject *s, const char *key, uint32_t *index, uint32_t *size)
{
    if (pn_scene_param_find(s->scene, key, index) != PN_OK) {
        PyErr_SetString(PyExc_KeyError, pn_context_message(s->ctx));
        return -1;
    }
    pn_param_info pi;
    pn_scene_param_info(s->scene, *index, &pi);
    *size = pi.size;
    return 0;
}

static PyObject *param_get_locked(SceneObject *s, PyObject *args)
{
    const char *key;
    if (!PyArg_ParseTuple(args, "s", &key) || scene_check(s)) return NULL;
    uint32_t i, size;
    if (find_param(s, key, &i, &size)) return NULL;
    PyObject *b = new_floats(size);
    if (!b) return NULL;
    pn_status st = pn_scene_param_get(s->scene, i, (float *)PyByteArray_AS_STRING(b));
    if (st != PN_OK) {
        Py_DECREF(b);
        return raise_status(st, pn_context_message(s->ctx));
    }
    return b;
}

static PyObject *param_set_locked(SceneObject *s, PyObject *args)
{
    const char *key;
    PyObject *obj;
    if (!PyArg_ParseTuple(args, "sO", &key, &obj) || scene_check(s)) return NULL;
    uint32_t i, size;
    if (find_param(s, key, &i, &size)) return NULL;
    Py_buffer v;
    if (get_buffer(obj, &v, "f", size, key)) return NULL;
    pn_status st = pn_scene_param_set(s->scene, i, v.buf);
    PyBuffer_Release(&v);
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    Py_RETURN_NONE;
}

static PyObject *commit_locked(SceneObject *s, PyObject *unused)
{
    (void)unused;
    if (scene_check(s)) return NULL;
    pn_status st;
    Py_BEGIN_ALLOW_THREADS
    st = pn_scene_commit(s->ctx, s->scene);
    Py_END_ALLOW_THREADS
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    Py_RETURN_NONE;
}

/* ---- renders that Ctrl-C interrupts ---------------------------------------- */

/* A render run on a thread of its own while the calling thread waits
 * without the GIL, waking every 50 ms to run Python's signal handlers: a
 * KeyboardInterrupt (or any exception a handler raises) sets s->cancel,
 * which the progress callback turns into PN_ERROR_CANCELLED, and the
 * exception is what the call raises. */
typedef struct render_job {
    pn_status (*run)(struct render_job *);
    SceneObject *s;
    uint32_t index;
    const float *in;
    const pn_render_options *ro;
    const pn_derivative_options *dopt;
    float *out;
    float **grads;
    pn_status st;
    PyThread_type_lock done;
} render_job;

static pn_status run_primal(render_job *j) { return pn_render(j->s->ctx, j->s->scene, j->ro, j->out); }
static pn_status run_forward(render_job *j)
{
    return pn_render_forward(j->s->ctx, j->s->scene, j->index, j->in, j->dopt, j->out);
}
static pn_status run_backward(render_job *j) { return pn_render_backward(j->s->ctx, j->s->scene, j->in, j->dopt, j->grads); }

static void job_main(void *arg)
{
    render_job *j = arg;
    j->st = j->run(j);
    PyThread_release_lock(j->done);
}

/* Runs j (the scene's lock held, the GIL held on entry and exit). */
static pn_status run_job(render_job *j)
{
    SceneObject *s = j->s;
    s->cancel = 0;
    pn_context_set_progress(s->ctx, progress_trampoline, s);
    j->done = PyThread_allocate_lock();
    if (!j->done || !PyThread_acquire_lock(j->done, NOWAIT_LOCK) ||
        PyThread_start_new_thread(job_main, j) == PYTHREAD_INVALID_THREAD_ID) {
        /* no thread: run here, not interruptible */
        Py_BEGIN_ALLOW_THREADS
        j->st = j->run(j);
        Py_END_ALLOW_THREADS
    } else {
        for (;;) {
            PyLockStatus got;
            Py_BEGIN_ALLOW_THREADS
            got = PyThread_acquire_lock_timed(j->done, 50000, 0);
            Py_END_ALLOW_THREADS
            if (got == PY_LOCK_ACQUIRED) break;
            if (!s->cancel && PyErr_CheckSignals() != 0) s->cancel = 1;
        }
    }
    if (j->done) PyThread_free_lock(j->done);
    pn_context_set_progress(s->ctx, NULL, NULL);
    return j->st;
}

/* Pixels * 3 of the scene's film. */
static size_t image_floats(SceneObject *s)
{
    pn_scene_info in;
    pn_scene_get_info(s->scene, &in);
    return (size_t)in.width * in.height * 3u;
}

static PyObject *render_locked(SceneObject *s, PyObject *args)
{
    pn_render_options o;
    memset(&o, 0, sizeof o);
    unsigned long long seed = 0;
    if (!PyArg_ParseTuple(args, "IKi", &o.spp, &seed, &o.has_seed) || scene_check(s)) return NULL;
    o.seed = seed;
    PyObject *b = new_floats(image_floats(s));
    if (!b) return NULL;
    render_job j = {.run = run_primal, .s = s, .ro = &o, .out = (float *)PyByteArray_AS_STRING(b)};
    pn_status st = run_job(&j);
    if (st != PN_OK) {
        Py_DECREF(b);
        return raise_status(st, pn_context_message(s->ctx));
    }
    return b;
}

/* Derivative options from (spp, sppc, sppp, sppi, seed, has_seed). */
static int parse_dopts(PyObject *t, pn_derivative_options *o)
{
    memset(o, 0, sizeof *o);
    unsigned long long seed = 0;
    if (!PyArg_ParseTuple(t, "IIIIKi", &o->spp, &o->sppc, &o->sppp, &o->sppi, &seed, &o->has_seed)) return -1;
    o->seed = seed;
    return 0;
}

static PyObject *forward_locked(SceneObject *s, PyObject *args)
{
    const char *key;
    PyObject *tangent, *opts;
    pn_derivative_options o;
    if (!PyArg_ParseTuple(args, "sOO!", &key, &tangent, &PyTuple_Type, &opts) || parse_dopts(opts, &o) ||
        scene_check(s))
        return NULL;
    uint32_t i, size;
    if (find_param(s, key, &i, &size)) return NULL;
    Py_buffer v;
    if (get_buffer(tangent, &v, "f", size, "tangent")) return NULL;
    PyObject *b = new_floats(image_floats(s));
    if (!b) {
        PyBuffer_Release(&v);
        return NULL;
    }
    render_job j = {.run = run_forward, .s = s, .index = i, .in = v.buf, .dopt = &o,
                    .out = (float *)PyByteArray_AS_STRING(b)};
    pn_status st = run_job(&j);
    PyBuffer_Release(&v);
    if (st != PN_OK) {
        Py_DECREF(b);
        return raise_status(st, pn_context_message(s->ctx));
    }
    return b;
}

/* backward(adjoint, keys, opts) -> {key: bytearray} for the keys asked
 * (every parameter when keys is None). */
static PyObject *backward_locked(SceneObject *s, PyObject *args)
{
    PyObject *adjoint, *keys, *opts;
    pn_derivative_options o;
    if (!PyArg_ParseTuple(args, "OOO!", &adjoint, &keys, &PyTuple_Type, &opts) || parse_dopts(opts, &o) ||
        scene_check(s))
        return NULL;
    uint32_t n = pn_scene_param_count(s->scene);
    PyObject *result = PyDict_New();
    float **grads = PyMem_Calloc(n ? n : 1, sizeof *grads);
    if (!result || !grads) {
        Py_XDECREF(result);
        PyMem_Free(grads);
        return PyErr_NoMemory();
    }
    Py_buffer v;
    v.obj = NULL;
    PyObject *seq = keys == Py_None ? NULL : PySequence_Fast(keys, "keys must be a sequence of strings");
    if (keys != Py_None && !seq) goto fail;
    Py_ssize_t nk = seq ? PySequence_Fast_GET_SIZE(seq) : (Py_ssize_t)n;
    for (Py_ssize_t k = 0; k < nk; ++k) {
        uint32_t i = (uint32_t)k, size;
        pn_param_info pi;
        if (seq) {
            PyObject *item = PySequence_Fast_GET_ITEM(seq, k);
            const char *key = PyUnicode_Check(item) ? PyUnicode_AsUTF8(item) : NULL;
            if (!key) {
                if (!PyErr_Occurred()) PyErr_Format(PyExc_TypeError, "keys must be strings, got %R", item);
                goto fail;
            }
            if (find_param(s, key, &i, &size)) goto fail;
        }
        pn_scene_param_info(s->scene, i, &pi);
        PyObject *b = new_floats(pi.size);
        if (!b || PyDict_SetItemString(result, pi.key, b) != 0) {
            Py_XDECREF(b);
            goto fail;
        }
        grads[i] = (float *)PyByteArray_AS_STRING(b);
        Py_DECREF(b); /* the dict holds it */
    }
    if (get_buffer(adjoint, &v, "f", (Py_ssize_t)image_floats(s), "adjoint")) {
        v.obj = NULL;
        goto fail;
    }
    render_job j = {.run = run_backward, .s = s, .in = v.buf, .dopt = &o, .grads = grads};
    pn_status st = run_job(&j);
    PyBuffer_Release(&v);
    Py_XDECREF(seq);
    PyMem_Free(grads);
    if (st != PN_OK) {
        Py_DECREF(result);
        return raise_status(st, pn_context_message(s->ctx));
    }
    return result;
fail:
    if (v.obj) PyBuffer_Release(&v);
    Py_XDECREF(seq);
    Py_DECREF(result);
    PyMem_Free(grads);
    return NULL;
}

static PyObject *set_mesh_locked(SceneObject *s, PyObject *args)
{
    const char *name;
    PyObject *pos, *faces, *uv = Py_None;
    if (!PyArg_ParseTuple(args, "sOO|O", &name, &pos, &faces, &uv) || scene_check(s)) return NULL;
    Py_buffer vp, vf, vt;
    vt.obj = NULL;
    if (get_buffer(pos, &vp, "f", -1, "positions")) return NULL;
    if (get_buffer(faces, &vf, "I", -1, "faces")) {
        PyBuffer_Release(&vp);
        return NULL;
    }
    Py_ssize_t nv = vp.len / 12, nf = vf.len / 12;
    pn_status st = PN_OK;
    const char *msg = NULL;
    if (vp.len % 12 || vf.len % 12 || nv > UINT32_MAX || nf > UINT32_MAX) {
        st = PN_ERROR_INVALID_ARGUMENT;
        msg = "positions and faces must hold 3 values per vertex and per face";
    } else if (uv != Py_None) {
        if (get_buffer(uv, &vt, "f", 2 * nv, "texcoords")) {
            vt.obj = NULL;
            PyBuffer_Release(&vp);
            PyBuffer_Release(&vf);
            return NULL;
        }
    }
    if (st == PN_OK) {
            Py_BEGIN_ALLOW_THREADS
        st = pn_scene_set_mesh(s->ctx, s->scene, name, vp.buf, (uint32_t)nv, vf.buf, (uint32_t)nf,
                               vt.obj ? vt.buf : NULL);
        Py_END_ALLOW_THREADS
            if (st != PN_OK) msg = pn_context_message(s->ctx);
    }
    PyBuffer_Release(&vp);
    PyBuffer_Release(&vf);
    if (vt.obj) PyBuffer_Release(&vt);
    if (st != PN_OK) return raise_status(st, msg);
    Py_RETURN_NONE;
}

/* mesh_faces(name) -> bytearray of uint32 (3 per face) */
static PyObject *mesh_faces_locked(SceneObject *s, PyObject *args)
{
    const char *name;
    if (!PyArg_ParseTuple(args, "s", &name)) return NULL;
    uint32_t n = 0;
    pn_status st = pn_scene_mesh_faces(s->scene, name, NULL, 0, &n);
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    PyObject *b = new_floats(3u * (size_t)n); /* 4-byte items */
    if (!b) return NULL;
    st = pn_scene_mesh_faces(s->scene, name, (uint32_t *)PyByteArray_AS_STRING(b), n, &n);
    if (st != PN_OK) {
        Py_DECREF(b);
        return raise_status(st, pn_context_message(s->ctx));
    }
    return b;
}

static PyObject *set_integrator_option_locked(SceneObject *s, PyObject *args)
{
    const char *name, *value;
    if (!PyArg_ParseTuple(args, "ss", &name, &value) || scene_check(s)) return NULL;
    pn_status st;
    Py_BEGIN_ALLOW_THREADS
    st = pn_scene_set_integrator_option(s->ctx, s->scene, name, value);
    Py_END_ALLOW_THREADS
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    Py_RETURN_NONE;
}

static PyObject *stats_locked(SceneObject *s, PyObject *unused)
{
    (void)unused;
    pn_render_stats rs;
    memset(&rs, 0, sizeof rs);
    pn_context_render_stats(s->ctx, &rs);
    return Py_BuildValue("{s:d,s:d,s:O,s:O,s:K,s:K,s:K,s:I}", "seconds", rs.seconds, "guiding_seconds",
                         rs.guiding_seconds, "guiding_truncated", rs.guiding_truncated ? Py_True : Py_False,
                         "guiding_reused", rs.guiding_reused ? Py_True : Py_False, "samples",
                         (unsigned long long)rs.samples, "rays", (unsigned long long)rs.rays, "nonfinite",
                         (unsigned long long)rs.nonfinite, "boundary_gaps", rs.boundary_gaps);
}

static PyObject *describe_locked(SceneObject *s, PyObject *args)
{
    int kind;
    unsigned index;
    if (!PyArg_ParseTuple(args, "iI", &kind, &index) || scene_check(s)) return NULL;
    if (kind < PN_OBJECT_SHAPE || kind > PN_OBJECT_TEXTURE) return PyErr_Format(PyExc_ValueError, "bad object kind %d", kind);
    pn_object_desc d;
    pn_status st = pn_scene_describe(s->scene, (pn_object_kind)kind, index, &d);
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    return Py_BuildValue("(sss)", d.id, d.type, d.detail);
}

static PyObject *set_threads_locked(SceneObject *s, PyObject *args)
{
    int threads;
    if (!PyArg_ParseTuple(args, "i", &threads)) return NULL;
    pn_context_set_threads(s->ctx, threads);
    Py_RETURN_NONE;
}

/* set_comm(rank, size, fn): the renders that follow share their work with
 * the group (fn: callable(send, counts) -> bytes, with an attribute `size`);
 * set_comm(0, 1, None) renders alone again. */
static PyObject *set_comm_locked(SceneObject *s, PyObject *args)
{
    unsigned int rank, size;
    PyObject *fn;
    if (!PyArg_ParseTuple(args, "IIO", &rank, &size, &fn)) return NULL;
    if (fn != Py_None && !PyCallable_Check(fn)) return PyErr_Format(PyExc_TypeError, "comm must be callable or None");
    pn_status st;
    if (fn == Py_None || size <= 1) {
        st = pn_context_set_comm(s->ctx, NULL);
        fn = NULL;
    } else {
        pn_comm c = {rank, size, comm_trampoline, s};
        st = pn_context_set_comm(s->ctx, &c);
    }
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    Py_XDECREF(s->comm);
    s->comm = fn;
    s->comm_size = fn ? size : 0;
    Py_XINCREF(s->comm);
    Py_RETURN_NONE;
}

static PyObject *set_sensor_locked(SceneObject *s, PyObject *args)
{
    unsigned int index;
    if (!PyArg_ParseTuple(args, "I", &index)) return NULL;
    if (scene_check(s)) return NULL;
    pn_status st = pn_scene_set_sensor(s->ctx, s->scene, index);
    if (st != PN_OK) return raise_status(st, pn_context_message(s->ctx));
    Py_RETURN_NONE;
}

static PyObject *set_progress_locked(SceneObject *s, PyObject *fn)
{
    if (fn != Py_None && !PyCallable_Check(fn)) return PyErr_Format(PyExc_TypeError, "progress must be callable or None");
    Py_XDECREF(s->progress);
    s->progress = fn == Py_None ? NULL : fn;
    Py_XINCREF(s->progress);
    Py_RETURN_NONE;
}


/* The methods: each holds the scene's lock throughout (waiting for it
 * without the GIL), so that a call from another thread never sees the scene
 * half changed. The progress callback runs while its render holds the lock:
 * a call from it into the same scene raises instead of waiting forever. */
#define LOCKED(name)                                                   \
    static PyObject *Scene_##name(SceneObject *s, PyObject *a)         \
    {                                                                  \
        if (scene_check(s)) return NULL;                               \
        if (s->callback_thread == PyThread_get_thread_ident())         \
            return PyErr_Format(Error, "a progress callback cannot "   \
                                "call into the scene it reports on");  \
        scene_lock(s);                                                 \
        PyObject *r = name##_locked(s, a);                             \
        scene_unlock(s);                                               \
        return r;                                                      \
    }
LOCKED(info)
LOCKED(params)
LOCKED(param_get)
LOCKED(param_set)
LOCKED(commit)
LOCKED(render)
LOCKED(forward)
LOCKED(backward)
LOCKED(set_mesh)
LOCKED(set_integrator_option)
LOCKED(stats)
LOCKED(describe)
LOCKED(set_progress)
LOCKED(set_threads)
LOCKED(set_sensor)
LOCKED(set_comm)
LOCKED(mesh_faces)

/* warnings() -> [str]: the warnings of the load that made the scene */
static PyObject *Scene_warnings(SceneObject *s, PyObject *unused)
{
    (void)unused;
    size_t n = pn_context_warning_count(s->ctx);
    PyObject *l = PyList_New((Py_ssize_t)n);
    if (!l) return NULL;
    for (size_t i = 0; i < n; ++i) {
        PyObject *m = PyUnicode_FromString(pn_context_warning(s->ctx, i));
        if (!m) {
            Py_DECREF(l);
            return NULL;
        }
        PyList_SET_ITEM(l, (Py_ssize_t)i, m);
    }
    return l;
}

static PyMethodDef Scene_methods[] = {
    {"warnings", (PyCFunction)Scene_warnings, METH_NOARGS, "warnings() -> [str], the warnings of the scene's load"},
    {"info", (PyCFunction)Scene_info, METH_NOARGS, "info() -> dict of the scene's summary figures"},
    {"params", (PyCFunction)Scene_params, METH_NOARGS, "params() -> [(key, size, kind)]"},
    {"param_get", (PyCFunction)Scene_param_get, METH_VARARGS, "param_get(key) -> bytearray of float32"},
    {"param_set", (PyCFunction)Scene_param_set, METH_VARARGS, "param_set(key, float32 buffer)"},
    {"commit", (PyCFunction)Scene_commit, METH_NOARGS, "commit(): brings derived data up to date"},
    {"render", (PyCFunction)Scene_render, METH_VARARGS, "render(spp, seed, has_seed) -> bytearray"},
    {"forward", (PyCFunction)Scene_forward, METH_VARARGS, "forward(key, tangent, opts) -> bytearray"},
    {"backward", (PyCFunction)Scene_backward, METH_VARARGS, "backward(adjoint, keys, opts) -> {key: bytearray}"},
    {"set_mesh", (PyCFunction)Scene_set_mesh, METH_VARARGS, "set_mesh(name, positions, faces, texcoords=None)"},
    {"set_integrator_option", (PyCFunction)Scene_set_integrator_option, METH_VARARGS,
     "set_integrator_option(name, value): as the <integrator> property of a scene file"},
    {"stats", (PyCFunction)Scene_stats, METH_NOARGS, "stats() -> dict of the last render's figures"},
    {"describe", (PyCFunction)Scene_describe, METH_VARARGS, "describe(kind, index) -> (id, type, detail)"},
    {"mesh_faces", (PyCFunction)Scene_mesh_faces, METH_VARARGS, "mesh_faces(name) -> bytearray of uint32"},
    {"set_threads", (PyCFunction)Scene_set_threads, METH_VARARGS, "set_threads(n): worker threads (<= 0: all cores)"},
    {"set_sensor", (PyCFunction)Scene_set_sensor, METH_VARARGS, "set_sensor(i): the sensor that renders"},
    {"set_comm", (PyCFunction)Scene_set_comm, METH_VARARGS,
     "set_comm(rank, size, fn or None): share renders with a process group (fn: its allgatherv)"},
    {"set_progress", (PyCFunction)Scene_set_progress, METH_O, "set_progress(callable(phase, fraction) or None)"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject SceneType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "penumbra._core.Scene",
    .tp_basicsize = sizeof(SceneObject),
    .tp_dealloc = (destructor)Scene_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A loaded scene and its rendering context (made by load_file, load_string, load_builtin).",
    .tp_methods = Scene_methods,
};

/* ---- images --------------------------------------------------------------- */

/* As raise_status, for image files: an unknown format or a malformed file is
 * a ValueError, not a SceneError. */
static PyObject *raise_image_status(pn_status st, const char *msg)
{
    if (st == PN_ERROR_PARSE || st == PN_ERROR_UNSUPPORTED) st = PN_ERROR_INVALID_ARGUMENT;
    return raise_status(st, msg);
}

/* write_image(path, width, height, channels, float32 buffer) */
static PyObject *mod_write_image(PyObject *self, PyObject *args)
{
    (void)self;
    const char *path;
    unsigned w, h, c;
    PyObject *obj;
    if (!PyArg_ParseTuple(args, "sIIIO", &path, &w, &h, &c, &obj)) return NULL;
    Py_buffer v;
    if (get_buffer(obj, &v, "f", (Py_ssize_t)w * h * c, "image")) return NULL;
    pn_context *ctx;
    if (pn_context_create(1, &ctx) != PN_OK) {
        PyBuffer_Release(&v);
        return PyErr_NoMemory();
    }
    pn_status st;
    Py_BEGIN_ALLOW_THREADS
    st = pn_image_write(ctx, path, w, h, c, v.buf);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&v);
    PyObject *r = st == PN_OK ? Py_NewRef(Py_None) : raise_image_status(st, pn_context_message(ctx));
    pn_context_destroy(ctx);
    return r;
}

/* read_image(path) -> (width, height, bytearray of float32 RGB) */
static PyObject *mod_read_image(PyObject *self, PyObject *args)
{
    (void)self;
    const char *path;
    if (!PyArg_ParseTuple(args, "s", &path)) return NULL;
    pn_context *ctx;
    if (pn_context_create(1, &ctx) != PN_OK) return PyErr_NoMemory();
    uint32_t w = 0, h = 0;
    float *data = NULL;
    pn_status st;
    Py_BEGIN_ALLOW_THREADS
    st = pn_image_read(ctx, path, &w, &h, &data);
    Py_END_ALLOW_THREADS
    PyObject *r = NULL;
    if (st != PN_OK) r = raise_image_status(st, pn_context_message(ctx));
    else {
        PyObject *b = PyByteArray_FromStringAndSize((const char *)data, (Py_ssize_t)((size_t)w * h * 3u * 4u));
        if (b) r = Py_BuildValue("(IIN)", w, h, b);
    }
    pn_free(data);
    pn_context_destroy(ctx);
    return r;
}

/* write_diverging_png(path, width, height, float32 rgb, range) -> range used */
static PyObject *mod_write_diverging_png(PyObject *self, PyObject *args)
{
    (void)self;
    const char *path;
    unsigned w, h;
    PyObject *obj;
    float range;
    if (!PyArg_ParseTuple(args, "sIIOf", &path, &w, &h, &obj, &range)) return NULL;
    Py_buffer v;
    if (get_buffer(obj, &v, "f", (Py_ssize_t)w * h * 3, "image")) return NULL;
    pn_context *ctx;
    if (pn_context_create(1, &ctx) != PN_OK) {
        PyBuffer_Release(&v);
        return PyErr_NoMemory();
    }
    float used = 0.0f;
    pn_status st = pn_image_write_diverging_png(ctx, path, w, h, v.buf, range, &used);
    PyBuffer_Release(&v);
    PyObject *r = st == PN_OK ? PyFloat_FromDouble((double)used) : raise_image_status(st, pn_context_message(ctx));
    pn_context_destroy(ctx);
    return r;
}

static PyMethodDef module_methods[] = {
    {"load_file", mod_load_file, METH_VARARGS, "load_file(path, base_dir, defines, threads, texture_mib, strict) -> Scene"},
    {"load_string", mod_load_string, METH_VARARGS, "load_string(xml, base_dir, defines, threads, texture_mib, strict) -> Scene"},
    {"load_builtin", mod_load_builtin, METH_VARARGS, "load_builtin(name, base_dir, defines, threads) -> Scene"},
    {"write_image", mod_write_image, METH_VARARGS, "write_image(path, width, height, channels, data)"},
    {"read_image", mod_read_image, METH_VARARGS, "read_image(path) -> (width, height, bytearray)"},
    {"write_diverging_png", mod_write_diverging_png, METH_VARARGS,
     "write_diverging_png(path, width, height, data, range) -> range used"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, .m_name = "penumbra._core",
    .m_doc = "The C binding of penumbra.h; use the penumbra package instead.", .m_size = -1,
    .m_methods = module_methods,
};

PyMODINIT_FUNC PyInit__core(void);
PyMODINIT_FUNC PyInit__core(void)
{
    PyObject *m = PyModule_Create(&module_def);
    if (!m || PyType_Ready(&SceneType) < 0) return NULL;
    Error = PyErr_NewExceptionWithDoc("penumbra.Error", "A failure inside penumbra.", PyExc_RuntimeError, NULL);
    PyObject *bases = Error ? PyTuple_Pack(2, Error, PyExc_ValueError) : NULL;
    SceneError = bases ? PyErr_NewExceptionWithDoc("penumbra.SceneError",
                                                   "A malformed or invalid scene; the message names file:line:column.",
                                                   bases, NULL)
                       : NULL;
    Py_XDECREF(bases);
    CancelledError = Error ? PyErr_NewExceptionWithDoc("penumbra.CancelledError",
                                                       "The progress callback cancelled the render.", Error, NULL)
                           : NULL;
    if (!SceneError || !CancelledError || PyModule_AddObjectRef(m, "Error", Error) < 0 ||
        PyModule_AddObjectRef(m, "SceneError", SceneError) < 0 ||
        PyModule_AddObjectRef(m, "CancelledError", CancelledError) < 0 ||
        PyModule_AddObjectRef(m, "Scene", (PyObject *)&SceneType) < 0 ||
        PyModule_AddIntConstant(m, "SPP_OFF", (long)PN_SPP_OFF) < 0 ||
        PyModule_AddIntConstant(m, "VERSION_MAJOR", PN_VERSION_MAJOR) < 0 ||
        PyModule_AddIntConstant(m, "VERSION_MINOR", PN_VERSION_MINOR) < 0 ||
        PyModule_AddIntConstant(m, "VERSION_PATCH", PN_VERSION_PATCH) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
