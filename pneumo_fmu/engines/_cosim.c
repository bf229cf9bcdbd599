/*
 * Compiled fast path of pneumo_fmu.engines.master.CoupledSystem.run: the whole
 * Gauss-Seidel or Jacobi loop, calling fmi2SetReal, fmi2GetReal and fmi2DoStep of the three
 * FMUs through their function pointers, on the master's shared exchange buffer, and filling
 * the record array in place.
 *
 * It makes exactly the FMI calls of the ctypes loop of master/coupled.py, in the same order, with
 * the same arguments (t = t0 + (k0 + j) Ts, a product, computed as Python computes it; the
 * file is compiled without floating-point contraction), and copies the same doubles into
 * the record: both paths give the same result bit for bit (a test checks it). The GIL is
 * held throughout: a pythonfmu FMU runs its slave in this interpreter.
 *
 * The ctypes loop stays the definition and the fallback where this file cannot be built.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdlib.h>
#include <string.h>

typedef int (*real_io_t)(void *, const unsigned int *, size_t, double *);
typedef int (*do_step_t)(void *, double, double, int);

enum { CTRL = 0, PLANT = 1, TRAJ = 2, N_FMU = 3 };
enum { CALL_SET = 0, CALL_GET = 1, CALL_STEP = 2 };

typedef struct {
    real_io_t set, get;
    do_step_t step;
    void *component;
    const unsigned int *vr_in, *vr_out;
    size_t n_in, n_out;
    double *in, *out;
} Fmu;

typedef struct {
    Fmu fmu[N_FMU];
    const double *values; /* the exchange buffer */
    Py_ssize_t n_cols;
    Py_ssize_t *cols; /* recorded positions in the exchange buffer */
    int jacobi;
} Loop;

static const char *CAPSULE = "pneumo_fmu.engines._cosim.Loop";

static void loop_free(PyObject *capsule)
{
    Loop *loop = (Loop *)PyCapsule_GetPointer(capsule, CAPSULE);
    if (loop) {
        free(loop->cols);
        free(loop);
    }
}

static void *as_pointer(PyObject *obj)
{
    return PyLong_AsVoidPtr(obj);
}

/* make(fmus, values, cols, jacobi) -> capsule
 *   fmus: 3 tuples (set, get, step, component, vr_in, n_in, in, vr_out, n_out, out) of ints
 *         (addresses and counts), in the order controller, plant, trajectory
 *   values: address of the exchange buffer; cols: sequence of recorded positions */
static PyObject *py_make(PyObject *self, PyObject *args)
{
    PyObject *fmus, *values, *cols;
    int jacobi;
    if (!PyArg_ParseTuple(args, "O!OOp", &PyTuple_Type, &fmus, &values, &cols, &jacobi))
        return NULL;
    if (PyTuple_GET_SIZE(fmus) != N_FMU) {
        PyErr_SetString(PyExc_ValueError, "make() needs the controller, plant and trajectory");
        return NULL;
    }
    PyObject *seq = PySequence_Fast(cols, "cols must be a sequence of int");
    if (!seq)
        return NULL;
    Loop *loop = calloc(1, sizeof(Loop));
    Py_ssize_t n_cols = PySequence_Fast_GET_SIZE(seq);
    if (!loop || !(loop->cols = malloc(sizeof(Py_ssize_t) * (n_cols ? n_cols : 1)))) {
        Py_DECREF(seq);
        free(loop);
        return PyErr_NoMemory();
    }
    loop->n_cols = n_cols;
    for (Py_ssize_t i = 0; i < n_cols; i++)
        loop->cols[i] = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(seq, i));
    Py_DECREF(seq);
    loop->values = as_pointer(values);
    loop->jacobi = jacobi;
    for (int i = 0; i < N_FMU; i++) {
        PyObject *f = PyTuple_GET_ITEM(fmus, i);
        if (!PyTuple_Check(f) || PyTuple_GET_SIZE(f) != 10) {
            PyErr_SetString(PyExc_ValueError, "each FMU is a tuple of 10 ints");
            break;
        }
        Fmu *m = &loop->fmu[i];
        m->set = (real_io_t)as_pointer(PyTuple_GET_ITEM(f, 0));
        m->get = (real_io_t)as_pointer(PyTuple_GET_ITEM(f, 1));
        m->step = (do_step_t)as_pointer(PyTuple_GET_ITEM(f, 2));
        m->component = as_pointer(PyTuple_GET_ITEM(f, 3));
        m->vr_in = as_pointer(PyTuple_GET_ITEM(f, 4));
        m->n_in = PyLong_AsSize_t(PyTuple_GET_ITEM(f, 5));
        m->in = as_pointer(PyTuple_GET_ITEM(f, 6));
        m->vr_out = as_pointer(PyTuple_GET_ITEM(f, 7));
        m->n_out = PyLong_AsSize_t(PyTuple_GET_ITEM(f, 8));
        m->out = as_pointer(PyTuple_GET_ITEM(f, 9));
        if (!m->set || !m->get || !m->step)
            PyErr_SetString(PyExc_ValueError, "null FMI function pointer");
    }
    if (PyErr_Occurred()) {
        free(loop->cols);
        free(loop);
        return NULL;
    }
    PyObject *capsule = PyCapsule_New(loop, CAPSULE, loop_free);
    if (!capsule) {
        free(loop->cols);
        free(loop);
    }
    return capsule;
}

#define CALL(expr, who, what)                                                                  \
    do {                                                                                       \
        int status_ = (expr);                                                                  \
        if (status_ > 1) {                                                                     \
            fail_fmu = (who);                                                                  \
            fail_call = (what);                                                                \
            fail_status = status_;                                                             \
            goto done;                                                                         \
        }                                                                                      \
    } while (0)

#define SET(i) CALL(F[i].set(F[i].component, F[i].vr_in, F[i].n_in, F[i].in), i, CALL_SET)
#define GET(i) CALL(F[i].get(F[i].component, F[i].vr_out, F[i].n_out, F[i].out), i, CALL_GET)
#define STEP(i) CALL(F[i].step(F[i].component, t, Ts, 1), i, CALL_STEP)

/* run(loop, n_steps, k0, t0, Ts, out) -> (steps done, fmu, call, status)
 *   out: writable C-contiguous float64 buffer of n_steps x (1 + n_cols)
 *   fmu = -1 when every step succeeded; otherwise the FMU (0 controller, 1 plant,
 *   2 trajectory), the call (0 set, 1 get, 2 step) and the status of the failing call, at
 *   step index "steps done" */
static PyObject *py_run(PyObject *self, PyObject *args)
{
    PyObject *capsule;
    Py_ssize_t n_steps, k0;
    double t0, Ts;
    Py_buffer view;
    if (!PyArg_ParseTuple(args, "Onnddw*", &capsule, &n_steps, &k0, &t0, &Ts, &view))
        return NULL;
    Loop *loop = (Loop *)PyCapsule_GetPointer(capsule, CAPSULE);
    if (!loop) {
        PyBuffer_Release(&view);
        return NULL;
    }
    Py_ssize_t width = 1 + loop->n_cols;
    if (n_steps < 0 || view.len < (Py_ssize_t)sizeof(double) * width * n_steps) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_ValueError, "out is smaller than n_steps rows of the record");
        return NULL;
    }
    double *rec = (double *)view.buf;
    const Fmu *F = loop->fmu;
    const double *values = loop->values;
    const Py_ssize_t *cols = loop->cols;
    const Py_ssize_t n_cols = loop->n_cols;
    int fail_fmu = -1, fail_call = 0, fail_status = 0;
    Py_ssize_t j = 0;
    if (loop->jacobi) {
        for (; j < n_steps; j++) {
            double t = t0 + (double)(k0 + j) * Ts;
            double *row = rec + j * width;
            row[0] = t;
            STEP(CTRL);
            STEP(PLANT);
            STEP(TRAJ);
            GET(CTRL);
            for (Py_ssize_t i = 0; i < n_cols; i++)
                row[1 + i] = values[cols[i]];
            GET(PLANT);
            GET(TRAJ);
            SET(CTRL);
            SET(PLANT);
        }
    } else {
        for (; j < n_steps; j++) {
            double t = t0 + (double)(k0 + j) * Ts;
            double *row = rec + j * width;
            row[0] = t;
            SET(CTRL);
            STEP(CTRL);
            GET(CTRL);
            for (Py_ssize_t i = 0; i < n_cols; i++)
                row[1 + i] = values[cols[i]];
            SET(PLANT);
            STEP(PLANT);
            STEP(TRAJ);
            GET(PLANT);
            GET(TRAJ);
        }
    }
done:
    PyBuffer_Release(&view);
    if (PyErr_Occurred()) /* a slave's Python error that pythonfmu left set */
        return NULL;
    return Py_BuildValue("(niii)", j, fail_fmu, fail_call, fail_status);
}

static PyMethodDef methods[] = {
    {"make", py_make, METH_VARARGS, "Pack the FMI functions and buffers of a coupled system."},
    {"run", py_run, METH_VARARGS, "Advance the coupled system n_steps, filling out in place."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_cosim",
                                    "Compiled co-simulation loop of pneumo_fmu.engines.master.",
                                    -1, methods};

PyMODINIT_FUNC PyInit__cosim(void)
{
    return PyModule_Create(&module);
}
