/* The values the loader keeps in C: one call into Python per communication step.
 *
 * A host's step is fmi2SetReal (the inputs), fmi2GetReal (the outputs), fmi2DoStep; each used
 * to enter Python (the GIL, Python lists and floats, the model's set/get path).  Here the
 * loader holds the instance's inputs and outputs in one array of doubles, shared with the
 * Python instance as a memoryview (its Python side: fmu_src/loader_values.py, which says what
 * the array holds and how the model fills it):
 *
 *   fmi2SetReal/SetBoolean  - inputs, all finite: written into the array, marked as set;
 *   fmi2GetReal/GetBoolean  - inputs and the kept outputs: read from the array.  An output the
 *                             model gave a formula for is evaluated in C (the leg controller's
 *                             torques: the PD law, eq. 4.12, on the joint states set and the
 *                             references and gains of the last step); one that depends directly
 *                             on an input set since the last step (ModelStructure) without one
 *                             is read from Python once (_lc_sync: the inputs set in C handed
 *                             over, the values back);
 *   fmi2DoStep              - one call, _lc_step: the inputs set in C handed over, do_step,
 *                             the values back.  None for a stateless model (Coordination) when
 *                             the model said its do_step would do nothing but take the step
 *                             (skip_h: nothing pending, not a sliver); its inputs set in C are
 *                             then handed over at the next call.
 *
 * Anything else goes to the model's own entry points as before (lc_pymodel.h), with the same
 * messages and statuses: a parameter, a non-finite value, a value reference or type the array
 * does not hold, a call before the model is initialized (the array is "armed" only by the model
 * after exitInitializationMode), and every other FMI function.  Before any such call the inputs
 * set in C are handed to the model (values_flush), after it the array is taken as stale
 * (values_invalidate) until the next step or sync writes it again; so the model sees the calls'
 * values in their order, and its FMU state, errors and pending problems are its own.
 *
 * Compiled out with LC_FAST_PATH 0 (tests/test_fast_path.py compares both builds).
 * Part of lc_loader.c (included once, at the end of lc_pymodel.h). */
#ifndef LC_VALUES_H
#define LC_VALUES_H

#ifndef LC_VALUES
#define LC_VALUES LC_FAST_PATH
#endif
#define VAL_HEADER 5      /* armed, t, h, mask of the inputs set in C, skip_h (loader_values.HEADER) */
#define VAL_VERSION 1     /* loader_values.LAYOUT_VERSION */
#define VAL_LAYOUT_HEAD 5 /* _lc_layout: version, n_in, n_out, n_aux, step_first */
#define VAL_IN_ITEMS 3    /* per input: vr, type, index in the input list */
#define VAL_OUT_ITEMS 10  /* per output: vr, type, deps, kind, 6 formula slots */
#define IN_AT(k) (VAL_LAYOUT_HEAD + VAL_IN_ITEMS * (Py_ssize_t)(k))
#define OUT_AT(v, k) (IN_AT((v)->n_in) + VAL_OUT_ITEMS * (Py_ssize_t)(k))
#define VAL_MAX_IN 52
#define VAL_MAX_VR 100000
#define PYBUF_WRITE_FLAG 0x200
enum { VAL_REAL = 0, VAL_BOOLEAN = 1 };
enum { VAL_NO_FORMULA = 0, VAL_PD = 1 };
/* the FMI states in which an output may be read from the array (after exitInitializationMode) */
#define VAL_READ_STATES (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_TERMINATED | ST_ERROR)

typedef struct {
    int type;
    uint64_t deps; /* the inputs (bits of their slots) it depends on directly */
    int kind;      /* VAL_NO_FORMULA, VAL_PD */
    int arg[6];    /* PD: aux a, out b, in c, aux d, out e, in f */
} ValOut;

struct Values {
    int valid;     /* the array holds the model's values (armed by the model) */
    int step_first; /* the outputs a step changes: out[step_first..n_out) (-1: all, and the inputs) */
    int unarmed;   /* a sync found the model not initialized: no new try before another call */
    uint64_t dirty;
    int n_in, n_out, n_aux, n_vr;
    int *slot;     /* per value reference < n_vr: k for input k, n_in + k for output k, -1 */
    int *in_type, *in_store; /* per input: its type, its index in the model's input list */
    ValOut *out;
    double *buf;   /* VAL_HEADER + n_in + n_out + n_aux */
    PyObject *view, *step, *sync, *step_fast;
    PyObject *store; /* the model's input list (_lc_store) as of the last full pull, or NULL */
};

static void values_free(Values *v)
{
    if (!v) return;
    if (v->view) {
        PyObject *r = call_method(v->view, NULL, "release", NULL, 0); /* a kept reference fails, not crashes */
        if (!r) py.PyErr_Clear();
        py_xdecref(r);
    }
    py_xdecref(v->view), py_xdecref(v->step), py_xdecref(v->sync), py_xdecref(v->step_fast), py_xdecref(v->store);
    free(v->slot), free(v->in_type), free(v->in_store), free(v->out), free(v->buf), free(v);
}

/* The instance's Python instance is going (GIL held). */
static void values_detach(Model *m)
{
    values_free(m->values);
    m->values = NULL;
}

static long layout_int(PyObject *list, Py_ssize_t i, int *bad)
{
    PyObject *x = py.PyList_GetItem(list, i);
    long n = x ? py.PyLong_AsLong(x) : -1;
    if (!x || py.PyErr_Occurred()) *bad = 1;
    return n;
}

/* After a new Python instance (GIL held): the array, if the model keeps values
 * (_lc_layout); without one every call goes to the model's entry points. */
static void values_attach(Model *m)
{
    values_detach(m);
    if (!LC_VALUES || !m->inst) return;
    PyObject *layout = call_method(m->inst, NULL, "_lc_layout", NULL, 0);
    Py_ssize_t n = layout ? py.PyList_Size(layout) : -1;
    Values *v = NULL;
    int bad = n < 0;
    if (n > VAL_LAYOUT_HEAD) {
        bad = !(v = calloc(1, sizeof *v));
        long version = bad ? 0 : layout_int(layout, 0, &bad);
        if (!bad) v->n_in = (int)layout_int(layout, 1, &bad), v->n_out = (int)layout_int(layout, 2, &bad),
                  v->n_aux = (int)layout_int(layout, 3, &bad), v->step_first = (int)layout_int(layout, 4, &bad);
        bad = bad || version != VAL_VERSION || v->n_in < 0 || v->n_in > VAL_MAX_IN || v->n_out < 0 || v->n_aux < 0 ||
              v->step_first < -1 || v->step_first > v->n_out ||
              n != VAL_LAYOUT_HEAD + VAL_IN_ITEMS * (Py_ssize_t)v->n_in + VAL_OUT_ITEMS * (Py_ssize_t)v->n_out;
        if (!bad) {
            v->in_type = calloc((size_t)v->n_in + 1, sizeof *v->in_type);
            v->in_store = calloc((size_t)v->n_in + 1, sizeof *v->in_store);
            v->out = calloc((size_t)v->n_out + 1, sizeof *v->out);
            v->buf = calloc(VAL_HEADER + (size_t)(v->n_in + v->n_out + v->n_aux), sizeof *v->buf);
            bad = !v->in_type || !v->in_store || !v->out || !v->buf;
        }
        int max_vr = -1;
        for (int k = 0; !bad && k < v->n_in + v->n_out; k++) {
            long vr = layout_int(layout, k < v->n_in ? IN_AT(k) : OUT_AT(v, k - v->n_in), &bad);
            if (vr < 0 || vr >= VAL_MAX_VR) bad = 1;
            if (vr > max_vr) max_vr = (int)vr;
        }
        if (!bad) {
            v->n_vr = max_vr + 1;
            bad = !(v->slot = malloc((size_t)v->n_vr * sizeof *v->slot));
        }
        for (int i = 0; !bad && i < v->n_vr; i++) v->slot[i] = -1;
        for (int k = 0; !bad && k < v->n_in; k++) {
            v->slot[layout_int(layout, IN_AT(k), &bad)] = k;
            v->in_type[k] = (int)layout_int(layout, IN_AT(k) + 1, &bad);
            v->in_store[k] = (int)layout_int(layout, IN_AT(k) + 2, &bad);
        }
        for (int k = 0; !bad && k < v->n_out; k++) {
            Py_ssize_t at = OUT_AT(v, k);
            ValOut *o = &v->out[k];
            v->slot[layout_int(layout, at, &bad)] = v->n_in + k;
            o->type = (int)layout_int(layout, at + 1, &bad);
            o->deps = (uint64_t)layout_int(layout, at + 2, &bad);
            o->kind = (int)layout_int(layout, at + 3, &bad);
            for (int j = 0; j < 6; j++) o->arg[j] = (int)layout_int(layout, at + 4 + j, &bad);
            if (o->kind == VAL_PD)
                for (int j = 0; j < 6; j++) {
                    int lim = j % 3 == 0 ? v->n_aux : j % 3 == 1 ? v->n_out : v->n_in;
                    if (o->arg[j] < 0 || o->arg[j] >= lim) bad = 1;
                }
            else if (o->kind != VAL_NO_FORMULA)
                bad = 1;
        }
        if (!bad) {
            Py_ssize_t bytes = (Py_ssize_t)((VAL_HEADER + v->n_in + v->n_out + v->n_aux) * sizeof(double));
            v->view = py.PyMemoryView_FromMemory((char *)v->buf, bytes, PYBUF_WRITE_FLAG);
            PyObject *r = v->view ? call_method(m->inst, NULL, "_lc_attach", &v->view, 1) : NULL;
            bad = !r;
            py_xdecref(r);
        }
        if (!bad) bad = !(v->step = py.PyObject_GetAttrString(m->inst, "_lc_step")) ||
                        !(v->sync = py.PyObject_GetAttrString(m->inst, "_lc_sync")) ||
                        !(v->step_fast = py.PyObject_GetAttrString(m->inst, "_lc_step_fast"));
    }
    py_xdecref(layout);
    if (py.PyErr_Occurred()) py.PyErr_Clear(); /* a model without the values: the calls as before */
    if (bad || n <= VAL_LAYOUT_HEAD) {
        values_free(v);
        return;
    }
    m->values = v;
}

/* After a full pull: the model's input list, which values_do_step writes into (GIL held). */
static void values_take_store(Model *m)
{
    Values *v = m->values;
    py_xdecref(v->store);
    v->store = v->valid && v->step_first >= 0 ? py.PyObject_GetAttrString(m->inst, "_lc_store") : NULL;
    if (!v->store) py.PyErr_Clear();
    else if (v->store == py.none) py.Py_DecRef(v->store), v->store = NULL;
}

/* One of the calls into the model that hand the values over (GIL held): its messages, and
 * whether the model armed the array. */
static int values_call(Model *m, PyObject *fn, const char *what, int *ok)
{
    Values *v = m->values;
    v->buf[0] = v->valid ? 1.0 : 0.0;
    v->buf[3] = (double)v->dirty;
    PyObject *r = py.PyObject_CallObject(fn, NULL);
    *ok = r ? py.PyObject_IsTrue(r) : -1;
    py_xdecref(r);
    v->dirty = 0;
    v->valid = r && v->buf[0] != 0.0;
    values_take_store(m);
    return model_after(m, *ok < 0, what) == fmi2OK;
}

/* Before another call into the model (GIL held): the inputs set in C handed over. */
static void values_flush(Model *m)
{
    int ok;
    if (m->values && m->values->dirty) values_call(m, m->values->sync, "handing over the inputs", &ok);
}

/* After another call into the model: the array is stale until the next step or sync. */
static void values_invalidate(Model *m)
{
    if (m->values) m->values->valid = m->values->unarmed = 0;
}

/* fmi2DoStep with the array armed and the model's input list known (GIL held): the inputs
 * set in C written into the list as Python floats (bools), as the model's set path stores
 * them; _lc_step_fast(t, h); its step_read() values into the array (or, if it returned
 * do_step's result, the full pull it made). */
static int values_step_fast(Model *m, fmi2Real t, fmi2Real h, fmi2Status *status)
{
    Values *v = m->values;
    const double *in = v->buf + VAL_HEADER;
    for (int k = 0; v->dirty && k < v->n_in; k++) {
        if (!(v->dirty >> k & 1)) continue;
        PyObject *x = v->in_type[k] == VAL_BOOLEAN ? py.PyBool_FromLong(in[k] != 0.0) : py.PyFloat_FromDouble(in[k]);
        if (!x || py.PyList_SetItem(v->store, v->in_store[k], x) < 0) { /* (SetItem took x) */
            py.PyErr_Clear(); /* not the list it was: the model's own hand-over (values_do_step) */
            py.Py_DecRef(v->store);
            v->store = NULL;
            return 0;
        }
    }
    v->dirty = 0;
    PyObject *a[2] = {py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h)}, *r = NULL;
    if (a[0] && a[1]) r = call_method(m->inst, v->step_fast, "_lc_step_fast", a, 2);
    py_xdecref(a[0]), py_xdecref(a[1]);
    int ok = -1;
    Py_ssize_t n = v->n_out - v->step_first;
    if (r && py.PyTuple_Size(r) == n) {
        double *out = v->buf + VAL_HEADER + v->n_in + v->step_first;
        for (Py_ssize_t i = 0; i < n; i++) out[i] = py.PyFloat_AsDouble(py.PyTuple_GetItem(r, i));
        ok = py.PyErr_Occurred() ? -1 : 1;
        v->valid = ok == 1;
    } else if (r) {
        py.PyErr_Clear(); /* (PyTuple_Size of a bool) */
        ok = py.PyObject_IsTrue(r);
        v->valid = v->buf[0] != 0.0;
        values_take_store(m);
    } else {
        v->valid = 0;
    }
    py_xdecref(r);
    fmi2Status st = model_after(m, ok < 0, "do_step");
    *status = st != fmi2OK ? st : ok == 1 ? fmi2OK : fmi2Discard;
    return 1;
}

/* fmi2DoStep with the array (GIL held): the status as model_do_step_gil gives it. */
static fmi2Status values_do_step(Model *m, fmi2Real t, fmi2Real h)
{
    Values *v = m->values;
    int ok;
    if (v->valid && h >= v->buf[4]) return fmi2OK; /* a stateless model's step (skip_h) */
    fmi2Status st;
    if (v->valid && v->store && values_step_fast(m, t, h, &st)) return st;
    v->buf[1] = t;
    v->buf[2] = h;
    v->unarmed = 0;
    if (!values_call(m, v->step, "do_step", &ok)) return fmi2Error;
    return ok == 1 ? fmi2OK : fmi2Discard; /* pythonfmu: False -> fmi2Discard */
}

/* The array armed, reading from Python once if needed (no GIL held); 1 if it is. */
static int values_ready(LC *c, Values *v, int sync)
{
    if (v->valid && !sync) return 1;
    if ((!v->valid && (v->unarmed || !(c->state & VAL_READ_STATES)))) return 0;
    PyGILState_STATE g = py.PyGILState_Ensure();
    int ok, fine = values_call(c->inner, v->sync, "reading the outputs", &ok);
    v->unarmed = !v->valid;
    py.PyGILState_Release(g);
    return fine && v->valid;
}

/* tau = Kp (theta_ref - theta) + Kd (dtheta_ref - dtheta), as the model computes it: each
 * product rounded on its own (no fused multiply-add). */
static double values_pd(const Values *v, const ValOut *o)
{
    const double *in = v->buf + VAL_HEADER, *out = in + v->n_in, *aux = out + v->n_out;
    volatile double p = aux[o->arg[0]] * (out[o->arg[1]] - in[o->arg[2]]);
    volatile double d = aux[o->arg[3]] * (out[o->arg[4]] - in[o->arg[5]]);
    return p + d;
}

/* fmi2GetReal (real) or fmi2GetBoolean (boolean; real NULL) from the array; 1 if served.
 * (The arrays are not NULL: CHECK_ARRAYS, nvr > 0.) */
static int values_get(LC *c, const fmi2ValueReference vr[], size_t nvr, fmi2Real real[], fmi2Boolean boolean[])
{
    Values *v = ((Model *)c->inner)->values;
    if (!v || nvr == 0) return 0;
    int type = real ? VAL_REAL : VAL_BOOLEAN, sync = 0;
    for (size_t i = 0; i < nvr; i++) {
        int k = vr[i] < (fmi2ValueReference)v->n_vr ? v->slot[vr[i]] : -1;
        if (k < 0) return 0;
        if (k < v->n_in) {
            if (v->in_type[k] != type) return 0;
        } else {
            const ValOut *o = &v->out[k - v->n_in];
            if (o->type != type) return 0;
            if ((o->deps & v->dirty) && o->kind == VAL_NO_FORMULA) sync = 1;
        }
    }
    if (!values_ready(c, v, sync)) return 0;
    const double *in = v->buf + VAL_HEADER, *out = in + v->n_in;
    for (size_t i = 0; i < nvr; i++) {
        int k = v->slot[vr[i]];
        double x;
        if (k < v->n_in) {
            x = in[k];
        } else {
            const ValOut *o = &v->out[k - v->n_in];
            x = o->kind == VAL_PD ? values_pd(v, o) : out[k - v->n_in];
        }
        if (real) real[i] = x;
        else boolean[i] = x != 0.0 ? fmi2True : fmi2False;
    }
    return 1;
}

/* fmi2SetReal (real) or fmi2SetBoolean (boolean; real NULL) of inputs into the array; 1 if served. */
static int values_set(LC *c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real real[],
                      const fmi2Boolean boolean[])
{
    Values *v = ((Model *)c->inner)->values;
    if (!v || !v->valid || nvr == 0) return 0;
    int type = real ? VAL_REAL : VAL_BOOLEAN;
    for (size_t i = 0; i < nvr; i++) {
        int k = vr[i] < (fmi2ValueReference)v->n_vr ? v->slot[vr[i]] : -1;
        if (k < 0 || k >= v->n_in || v->in_type[k] != type || (real && !isfinite(real[i]))) return 0;
    }
    double *in = v->buf + VAL_HEADER;
    for (size_t i = 0; i < nvr; i++) {
        int k = v->slot[vr[i]];
        in[k] = real ? real[i] : boolean[i] ? 1.0 : 0.0;
        v->dirty |= (uint64_t)1 << k;
    }
    return 1;
}

#endif
