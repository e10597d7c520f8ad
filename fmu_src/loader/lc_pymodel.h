/* The model's Python instance behind the FMI calls: what pythonfmu 0.7's binary did (its
 * C++ PySlaveInstance), in C over the stable ABI table of lc_python_abi.h, so that the FMU
 * needs no pythonfmu binary and no libstdc++.  The Python side is pythonfmu's run-time
 * protocol, unchanged: resources/ first on sys.path, the module named in
 * resources/slavemodule.txt imported, its class deriving deepest from Fmi2Slave called with
 * instance_name, resources and visible; then per FMI call the method pythonfmu calls
 * (set_real(vrs, values), get_real(vrs), do_step(t, h) -> bool, setup_experiment(start, stop,
 * tolerance), _get_fmu_state(), ...), with the same arguments (lists of int and float), and
 * the model's queued log messages (_get_log_queue()) passed on after each call.
 *
 * The bound methods of the four calls of every communication step (set_real, get_real,
 * get_boolean, do_step) and their value-reference lists (the last FAST_KEYS per call kind)
 * are kept per instance; compiled with -DLC_FAST_PATH=0 every call looks the method up by
 * name and builds its lists anew, as pythonfmu did (tests/test_fast_path.py: the same floats).
 * A Python exception in a call is reported (status fmi2Fatal to inner_logger, which makes it
 * an error) and the instance stays intact (pythonfmu 0.7 dropped its references to it).
 *
 * With the values kept in C (lc_values.h) fmi2SetReal/GetReal/SetBoolean/GetBoolean of inputs and
 * outputs do not reach this file, and fmi2DoStep is one call (_lc_step); every other call hands
 * the inputs set in C over first (values_flush) and makes the array stale after it.
 *
 * Each function takes the GIL (PyGILState_Ensure/Release) around its Python calls.
 * Part of lc_loader.c (included once, after inner_logger). */
#ifndef LC_PYMODEL_H
#define LC_PYMODEL_H

#ifndef LC_FAST_PATH
#define LC_FAST_PATH 1
#endif
#define FAST_MAX_VR 64
#define FAST_KEYS 4
enum { FK_SET_REAL, FK_GET_REAL, FK_GET_BOOLEAN, FK_KINDS };
enum { MM_SET_REAL, MM_GET_REAL, MM_GET_BOOLEAN, MM_DO_STEP, MM_KEPT };
static const char *const KEPT_METHODS[MM_KEPT] = {"set_real", "get_real", "get_boolean", "do_step"};

typedef struct {
    size_t n;
    fmi2ValueReference vr[FAST_MAX_VR];
    PyObject *list;
} FastKey;

typedef struct Values Values; /* lc_values.h */
struct Model;
static void values_attach(struct Model *m);
static void values_detach(struct Model *m);
static void values_flush(struct Model *m);
static void values_invalidate(struct Model *m);
static fmi2Status values_do_step(struct Model *m, fmi2Real t, fmi2Real h);

typedef struct Model {
    PyObject *cls, *inst, *queue;
    Values *values;           /* the values kept in C (lc_values.h), NULL: none */
    PyObject *kept[MM_KEPT];  /* bound methods (LC_FAST_PATH) */
    FastKey keys[FK_KINDS][FAST_KEYS];
    int next[FK_KINDS];
    PyObject *strings;        /* fmi2GetString's last results, valid until the next call */
    fmi2CallbackFunctions cb; /* inner_logger and the slot */
    char *name, *resources;
    int visible;
    int attached;             /* counted in its resources folder's PathRef (alive, not pooled) */
} Model;

/* sys.path holds an FMU's resources folder (first, as pythonfmu put it) while an instance of it
 * is alive, not pooled: pythonfmu left it there for good, so a host that unpacks each FMU into
 * a temporary folder (fmpy's simulate_fmu) kept one dead folder on sys.path per run.  One
 * PathRef per folder, counting its live instances; all under the GIL. */
typedef struct PathRef {
    char *dir;
    int count, inserted; /* inserted: put there by the loader (else it was on sys.path already) */
    struct PathRef *next;
} PathRef;
static PathRef *g_paths;

/* the index of `dir` in sys.path, or -1 */
static Py_ssize_t path_index(PyObject *sys_path, const char *dir)
{
    Py_ssize_t n = py.PyList_Size(sys_path);
    for (Py_ssize_t i = 0; i < n; i++) {
        char s[PATH_MAX];
        py_text(py.PyList_GetItem(sys_path, i), s, sizeof s);
        if (strcmp(s, dir) == 0) return i;
    }
    return -1;
}

static PathRef *path_ref(const char *dir)
{
    for (PathRef *r = g_paths; r; r = r->next)
        if (strcmp(r->dir, dir) == 0) return r;
    PathRef *r = calloc(1, sizeof *r);
    if (!r || !(r->dir = strdup(dir))) {
        free(r);
        return NULL;
    }
    r->next = g_paths;
    g_paths = r;
    return r;
}

/* The instance is alive: its resources folder first on sys.path (GIL held); 0 on success. */
static int model_attach_gil(Model *m)
{
    if (m->attached) return 0;
    PathRef *r = path_ref(m->resources);
    PyObject *sys_path = py.PySys_GetObject("path"); /* borrowed */
    if (!r || !sys_path) return -1;
    if (r->count == 0 && path_index(sys_path, m->resources) < 0) {
        PyObject *res = py.PyUnicode_FromString(m->resources);
        int bad = !res || py.PyList_Insert(sys_path, 0, res) != 0;
        py_xdecref(res);
        if (bad) return -1;
        r->inserted = 1;
    }
    r->count++;
    m->attached = 1;
    return 0;
}

/* The instance is freed or pooled: the last one of its folder takes the folder off sys.path
 * (if the loader put it there).  GIL held. */
static void model_detach_gil(Model *m)
{
    if (!m->attached) return;
    m->attached = 0;
    PathRef *r = path_ref(m->resources);
    if (!r || --r->count > 0 || !r->inserted) return;
    r->inserted = 0;
    PyObject *sys_path = py.PySys_GetObject("path");
    Py_ssize_t i = sys_path ? path_index(sys_path, m->resources) : -1;
    if (i >= 0 && py.PyList_SetSlice(sys_path, i, i + 1, NULL) < 0) py.PyErr_Clear();
}

static void model_attach(fmi2Component c)
{
    PyGILState_STATE g = py.PyGILState_Ensure();
    if (model_attach_gil(c) != 0 && py.PyErr_Occurred()) py.PyErr_Clear();
    py.PyGILState_Release(g);
}

static void model_detach(fmi2Component c)
{
    PyGILState_STATE g = py.PyGILState_Ensure();
    model_detach_gil(c);
    py.PyGILState_Release(g);
}

static void model_log(Model *m, fmi2Status st, const char *text)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, st, "", text); /* a literal */
}

/* The model's queued log messages to the logger, then the queue emptied (GIL held). */
static void model_send_logs(Model *m)
{
    if (!m->queue) return;
    Py_ssize_t n = py.PyList_Size(m->queue);
    if (n < 0) py.PyErr_Clear();
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *msg = py.PyList_GetItem(m->queue, i);
        PyObject *st = msg ? py.PyObject_GetAttrString(msg, "status") : NULL;
        PyObject *cat = msg ? py.PyObject_GetAttrString(msg, "category") : NULL;
        PyObject *text = msg ? py.PyObject_GetAttrString(msg, "msg") : NULL;
        long status = st ? py.PyLong_AsLong(st) : (long)fmi2Error;
        char ctext[256], mtext[2048];
        py_text(cat && cat != py.none ? cat : NULL, ctext, sizeof ctext);
        py_text(text, mtext, sizeof mtext);
        if (py.PyErr_Occurred()) py.PyErr_Clear();
        if (m->cb.logger)
            m->cb.logger(m->cb.componentEnvironment, m->name, (fmi2Status)status, ctext,
                         text ? mtext : "(a log message of the model that could not be read)");
        py_xdecref(st), py_xdecref(cat), py_xdecref(text);
    }
    if (n > 0 && py.PyList_SetSlice(m->queue, 0, n, NULL) < 0) py.PyErr_Clear();
}

/* After a Python call (GIL held): its messages, then the exception if it raised; the status. */
static fmi2Status model_after(Model *m, int raised, const char *what)
{
    char text[2048] = "";
    if (raised) {
        char exc[1800];
        if (py.PyErr_Occurred()) py_exception_text(exc, sizeof exc);
        else snprintf(exc, sizeof exc, "it returned what it must not");
        snprintf(text, sizeof text, "%s: %s", what, exc);
    }
    model_send_logs(m);
    if (!raised) return fmi2OK;
    model_log(m, fmi2Fatal, text);
    return fmi2Error;
}

/* obj.name(*args) with args[0..n) borrowed; a new reference or NULL (exception set). */
static PyObject *call_method(PyObject *obj, PyObject *bound, const char *name, PyObject *const *args, int n)
{
    PyObject *fn = bound;
    if (!fn && !(fn = py.PyObject_GetAttrString(obj, name))) return NULL;
    PyObject *tuple = py.PyTuple_New(n), *r = NULL;
    if (tuple) {
        for (int i = 0; i < n; i++) {
            py.Py_IncRef(args[i]);
            py.PyTuple_SetItem(tuple, i, args[i]);
        }
        r = py.PyObject_CallObject(fn, tuple);
        py.Py_DecRef(tuple);
    }
    if (!bound) py.Py_DecRef(fn);
    return r;
}

/* A list of the value references as Python ints; with LC_FAST_PATH kept per call site
 * (borrowed then), else new (*fresh = 1: the caller releases it). */
static PyObject *vr_list(Model *m, int kind, const fmi2ValueReference vr[], size_t nvr, int *fresh)
{
    *fresh = 0;
    if (LC_FAST_PATH && kind >= 0 && nvr <= FAST_MAX_VR)
        for (int k = 0; k < FAST_KEYS; k++) {
            FastKey *e = &m->keys[kind][k];
            if (e->list && e->n == nvr && memcmp(e->vr, vr, nvr * sizeof *vr) == 0) return e->list;
        }
    PyObject *list = py.PyList_New((Py_ssize_t)nvr);
    if (!list) return NULL;
    for (size_t i = 0; i < nvr; i++)
        if (py.PyList_SetItem(list, (Py_ssize_t)i, py.PyLong_FromUnsignedLong((unsigned long)vr[i])) < 0) {
            py.Py_DecRef(list);
            return NULL;
        }
    if (LC_FAST_PATH && kind >= 0 && nvr <= FAST_MAX_VR) {
        FastKey *e = &m->keys[kind][m->next[kind]];
        m->next[kind] = (m->next[kind] + 1) % FAST_KEYS;
        py_xdecref(e->list);
        e->list = list;
        e->n = nvr;
        memcpy(e->vr, vr, nvr * sizeof *vr);
        return list;
    }
    *fresh = 1;
    return list;
}

static void model_drop_instance(Model *m)
{
    values_detach(m);
    for (int i = 0; i < MM_KEPT; i++) py_xdecref(m->kept[i]), m->kept[i] = NULL;
    for (int k = 0; k < FK_KINDS; k++)
        for (int i = 0; i < FAST_KEYS; i++) py_xdecref(m->keys[k][i].list), m->keys[k][i].list = NULL;
    py_xdecref(m->queue), py_xdecref(m->inst), py_xdecref(m->strings);
    m->queue = m->inst = m->strings = NULL;
}

/* A new Python instance of the model's class (GIL held); 0 on success. */
static int model_create(Model *m)
{
    model_drop_instance(m);
    PyObject *args = py.PyTuple_New(0), *kw = py.PyDict_New();
    PyObject *name = py.PyUnicode_FromString(m->name), *res = py.PyUnicode_FromString(m->resources);
    PyObject *vis = py.PyLong_FromLong(m->visible);
    if (args && kw && name && res && vis && py.PyDict_SetItemString(kw, "instance_name", name) == 0 &&
        py.PyDict_SetItemString(kw, "resources", res) == 0 && py.PyDict_SetItemString(kw, "visible", vis) == 0)
        m->inst = py.PyObject_Call(m->cls, args, kw);
    py_xdecref(args), py_xdecref(kw), py_xdecref(name), py_xdecref(res), py_xdecref(vis);
    if (m->inst) m->queue = call_method(m->inst, NULL, "_get_log_queue", NULL, 0);
    for (int i = 0; LC_FAST_PATH && m->queue && i < MM_KEPT; i++)
        if (!(m->kept[i] = py.PyObject_GetAttrString(m->inst, KEPT_METHODS[i]))) break;
    if (m->queue && !py.PyErr_Occurred()) values_attach(m);
    return model_after(m, !m->inst || !m->queue || py.PyErr_Occurred(), "creating the model's instance") == fmi2OK
               ? 0 : -1;
}

/* The class in `module` deriving deepest from a class named Fmi2Slave (GIL held). */
static PyObject *find_slave_class(PyObject *module)
{
    PyObject *dict = py.PyModule_GetDict(module), *key, *value, *best = NULL;
    Py_ssize_t pos = 0, depth = 0;
    while (dict && py.PyDict_Next(dict, &pos, &key, &value)) {
        PyObject *mro = py.PyObject_GetAttrString(value, "__mro__");
        Py_ssize_t n = mro ? py.PyTuple_Size(mro) : -1;
        if (n < 0) py.PyErr_Clear();
        for (Py_ssize_t i = 1; i < n; i++) {
            char cname[64];
            PyObject *nm = py.PyObject_GetAttrString(py.PyTuple_GetItem(mro, i), "__name__");
            py_text(nm, cname, sizeof cname);
            py_xdecref(nm);
            if (i > depth && strcmp(cname, "Fmi2Slave") == 0) depth = i, best = value;
        }
        py_xdecref(mro);
        if (py.PyErr_Occurred()) py.PyErr_Clear();
    }
    if (best) py.Py_IncRef(best);
    return best;
}

static void model_free(Model *m)
{
    if (!m) return;
    if (m->cls || m->attached) {
        PyGILState_STATE g = py.PyGILState_Ensure();
        model_drop_instance(m);
        py_xdecref(m->cls);
        model_detach_gil(m);
        py.PyGILState_Release(g);
    }
    free(m->name), free(m->resources), free(m);
}

/* ------------------------------------------------------------ the calls (InnerApi) */
static fmi2Component model_instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                       const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    (void)type, (void)guid, (void)logging;
    Model *m = calloc(1, sizeof *m);
    if (!m || !(m->name = strdup(name)) || !(m->resources = strdup(resources))) {
        if (m) free(m->name), free(m);
        return NULL;
    }
    m->cb = *cb;
    m->visible = visible ? 1 : 0;
    char path[PATH_MAX + 64], module[256] = "", text[PATH_MAX + 512];
    snprintf(path, sizeof path, "%s/slavemodule.txt", resources);
    char *t = read_text(path, 255), *rest = t, *line = t ? next_line(&rest) : NULL;
    if (line) snprintf(module, sizeof module, "%s", line);
    free(t);
    if (!module[0]) {
        snprintf(text, sizeof text, "cannot read the model's module name from %s", path);
        model_log(m, fmi2Error, text);
        model_free(m);
        return NULL;
    }
    PyGILState_STATE g = py.PyGILState_Ensure();
    int ok = model_attach_gil(m) == 0; /* first on sys.path (as pythonfmu), while the instance lives */
    /* no .pyc written into the unpacked FMU, in any interpreter (a host's own too): the
     * import with sys.dont_write_bytecode set, then the host's setting back */
    PyObject *dont = py.PySys_GetObject("dont_write_bytecode"); /* borrowed */
    if (dont) py.Py_IncRef(dont);
    PyObject *yes = py.PyBool_FromLong(1);
    if (yes && py.PySys_SetObject("dont_write_bytecode", yes) < 0) py.PyErr_Clear();
    py_xdecref(yes);
    PyObject *mod = ok ? py.PyImport_ImportModule(module) : NULL;
    if (dont) {
        PyObject *exc_type = NULL, *exc_value = NULL, *exc_tb = NULL;
        py.PyErr_Fetch(&exc_type, &exc_value, &exc_tb);
        if (py.PySys_SetObject("dont_write_bytecode", dont) < 0) py.PyErr_Clear();
        py.PyErr_Restore(exc_type, exc_value, exc_tb);
        py.Py_DecRef(dont);
    }
    if (mod) {
        m->cls = find_slave_class(mod);
        py.Py_DecRef(mod);
    }
    if (!m->cls) {
        snprintf(text, sizeof text, "importing the model's module %s from %s", module, resources);
        if (mod && !py.PyErr_Occurred()) {
            snprintf(text, sizeof text, "module %s (%s) defines no class deriving from Fmi2Slave", module, resources);
            model_log(m, fmi2Error, text);
        } else {
            model_after(m, 1, text);
        }
        py.PyGILState_Release(g);
        model_free(m);
        return NULL;
    }
    ok = model_create(m) == 0;
    py.PyGILState_Release(g);
    if (!ok) {
        model_free(m);
        return NULL;
    }
    return m;
}

static void model_free_instance(fmi2Component c) { model_free(c); }

/* a method call with no arguments (or the given ones), its messages, its status */
static fmi2Status model_call(Model *m, const char *name, PyObject *const *args, int n)
{
    PyObject *r = call_method(m->inst, NULL, name, args, n);
    fmi2Status st = model_after(m, !r, name);
    py_xdecref(r);
    return st;
}

#define GIL_CALL(expr)                                                                                  \
    PyGILState_STATE g = py.PyGILState_Ensure();                                                        \
    values_flush(c);                                                                                    \
    fmi2Status st = (expr);                                                                             \
    values_invalidate(c);                                                                               \
    py.PyGILState_Release(g);                                                                           \
    return st

static fmi2Status model_setup_experiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                                         fmi2Boolean stop_defined, fmi2Real stop)
{
    Model *m = c;
    PyGILState_STATE g = py.PyGILState_Ensure();
    values_flush(m);
    values_invalidate(m);
    PyObject *a[3] = {py.PyFloat_FromDouble(start), stop_defined ? py.PyFloat_FromDouble(stop) : py.none,
                      tol_defined ? py.PyFloat_FromDouble(tol) : py.none};
    if (!stop_defined) py.Py_IncRef(py.none);
    if (!tol_defined) py.Py_IncRef(py.none);
    fmi2Status st = a[0] && a[1] && a[2] ? model_call(m, "setup_experiment", a, 3) : model_after(m, 1, "setup_experiment");
    py_xdecref(a[0]), py_xdecref(a[1]), py_xdecref(a[2]);
    py.PyGILState_Release(g);
    return st;
}

static fmi2Status model_enter_init(fmi2Component c) { GIL_CALL(model_call(c, "enter_initialization_mode", NULL, 0)); }
static fmi2Status model_exit_init(fmi2Component c) { GIL_CALL(model_call(c, "exit_initialization_mode", NULL, 0)); }
static fmi2Status model_terminate(fmi2Component c) { GIL_CALL(model_call(c, "terminate", NULL, 0)); }
static fmi2Status model_reset(fmi2Component c) { GIL_CALL(model_create(c) == 0 ? fmi2OK : fmi2Error); }

/* get_<kind>(vrs) -> a list of nvr values, converted by `put` into the array (GIL held) */
static fmi2Status model_get(Model *m, int kind, const char *name, int method, const fmi2ValueReference vr[],
                            size_t nvr, void (*put)(Model *, PyObject *, size_t, void *), void *out)
{
    int fresh;
    PyObject *vrs = vr_list(m, kind, vr, nvr, &fresh);
    PyObject *r = vrs ? call_method(m->inst, method >= 0 ? m->kept[method] : NULL, name, &vrs, 1) : NULL;
    int bad = !r || py.PyList_Size(r) < (Py_ssize_t)nvr;
    for (size_t i = 0; !bad && i < nvr; i++) {
        put(m, py.PyList_GetItem(r, (Py_ssize_t)i), i, out);
        bad = py.PyErr_Occurred() != NULL;
    }
    if (fresh) py_xdecref(vrs);
    fmi2Status st = model_after(m, bad, name);
    py_xdecref(r);
    return st;
}

static void put_real(Model *m, PyObject *x, size_t i, void *out) { (void)m, ((fmi2Real *)out)[i] = py.PyFloat_AsDouble(x); }
static void put_integer(Model *m, PyObject *x, size_t i, void *out)
{
    (void)m, ((fmi2Integer *)out)[i] = (fmi2Integer)py.PyLong_AsLong(x);
}
static void put_boolean(Model *m, PyObject *x, size_t i, void *out)
{
    (void)m, ((fmi2Boolean *)out)[i] = py.PyObject_IsTrue(x) == 1 ? fmi2True : fmi2False;
}
static void put_string(Model *m, PyObject *x, size_t i, void *out)
{
    PyObject *b = py.PyUnicode_AsUTF8String(x);
    ((fmi2String *)out)[i] = b ? py.PyBytes_AsString(b) : "";
    if (b && py.PyList_SetItem(m->strings, (Py_ssize_t)i, b) < 0) py.PyErr_Clear();
}

static fmi2Status model_get_real(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real v[])
{
    GIL_CALL(model_get(c, FK_GET_REAL, "get_real", LC_FAST_PATH ? MM_GET_REAL : -1, vr, nvr, put_real, v));
}
static fmi2Status model_get_integer(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer v[])
{
    GIL_CALL(model_get(c, -1, "get_integer", -1, vr, nvr, put_integer, v));
}
static fmi2Status model_get_boolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean v[])
{
    GIL_CALL(model_get(c, FK_GET_BOOLEAN, "get_boolean", LC_FAST_PATH ? MM_GET_BOOLEAN : -1, vr, nvr, put_boolean, v));
}
static fmi2Status model_get_string(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String v[])
{
    Model *m = c;
    PyGILState_STATE g = py.PyGILState_Ensure();
    values_flush(m);
    values_invalidate(m);
    py_xdecref(m->strings);
    m->strings = py.PyList_New((Py_ssize_t)nvr);
    fmi2Status st = m->strings ? model_get(m, -1, "get_string", -1, vr, nvr, put_string, v)
                               : model_after(m, 1, "get_string");
    py.PyGILState_Release(g);
    return st;
}

/* set_<kind>(vrs, values), the values made by `make` (GIL held) */
static fmi2Status model_set(Model *m, int kind, const char *name, int method, const fmi2ValueReference vr[],
                            size_t nvr, PyObject *(*make)(const void *, size_t), const void *values)
{
    int fresh;
    PyObject *vrs = vr_list(m, kind, vr, nvr, &fresh), *vals = vrs ? py.PyList_New((Py_ssize_t)nvr) : NULL, *r = NULL;
    size_t i = 0;
    for (; vals && i < nvr; i++) {
        PyObject *x = make(values, i);
        if (!x || py.PyList_SetItem(vals, (Py_ssize_t)i, x) < 0) break;
    }
    if (vals && i == nvr) {
        PyObject *args[2] = {vrs, vals};
        r = call_method(m->inst, method >= 0 ? m->kept[method] : NULL, name, args, 2);
    }
    if (fresh) py_xdecref(vrs);
    py_xdecref(vals);
    fmi2Status st = model_after(m, !r, name);
    py_xdecref(r);
    return st;
}

static PyObject *make_real(const void *v, size_t i) { return py.PyFloat_FromDouble(((const fmi2Real *)v)[i]); }
static PyObject *make_integer(const void *v, size_t i) { return py.PyLong_FromLong(((const fmi2Integer *)v)[i]); }
static PyObject *make_boolean(const void *v, size_t i) { return py.PyBool_FromLong(((const fmi2Boolean *)v)[i]); }
static PyObject *make_string(const void *v, size_t i)
{
    const char *s = ((const fmi2String *)v)[i];
    return py.PyUnicode_FromString(s ? s : "");
}

static fmi2Status model_set_real(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real v[])
{
    GIL_CALL(model_set(c, FK_SET_REAL, "set_real", LC_FAST_PATH ? MM_SET_REAL : -1, vr, nvr, make_real, v));
}
static fmi2Status model_set_integer(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer v[])
{
    GIL_CALL(model_set(c, -1, "set_integer", -1, vr, nvr, make_integer, v));
}
static fmi2Status model_set_boolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean v[])
{
    GIL_CALL(model_set(c, -1, "set_boolean", -1, vr, nvr, make_boolean, v));
}
static fmi2Status model_set_string(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String v[])
{
    GIL_CALL(model_set(c, -1, "set_string", -1, vr, nvr, make_string, v));
}

static fmi2Status model_do_step_gil(Model *m, fmi2Real t, fmi2Real h)
{
    PyObject *a[2] = {py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h)}, *r = NULL;
    if (a[0] && a[1]) r = call_method(m->inst, LC_FAST_PATH ? m->kept[MM_DO_STEP] : NULL, "do_step", a, 2);
    int ok = r ? py.PyObject_IsTrue(r) : -1;
    py_xdecref(a[0]), py_xdecref(a[1]), py_xdecref(r);
    fmi2Status st = model_after(m, ok < 0, "do_step");
    return st != fmi2OK ? st : ok == 1 ? fmi2OK : fmi2Discard; /* pythonfmu: False -> fmi2Discard */
}

static fmi2Status model_do_step(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    (void)no_set_prior;
    Model *m = c;
    if (m->values) {
        PyGILState_STATE g = py.PyGILState_Ensure();
        fmi2Status st = values_do_step(m, t, h);
        py.PyGILState_Release(g);
        return st;
    }
    GIL_CALL(model_do_step_gil(c, t, h));
}

/* FMU states: the object _get_fmu_state() returns, held as the fmi2FMUstate */
static fmi2Status model_get_state_gil(Model *m, fmi2FMUstate *s)
{
    PyObject *r = call_method(m->inst, NULL, "_get_fmu_state", NULL, 0);
    fmi2Status st = model_after(m, !r, "_get_fmu_state");
    if (r) *s = r;
    return st;
}
static fmi2Status model_get_state(fmi2Component c, fmi2FMUstate *s) { GIL_CALL(model_get_state_gil(c, s)); }
static fmi2Status model_set_state(fmi2Component c, fmi2FMUstate s)
{
    PyObject *a = s;
    GIL_CALL(model_call(c, "_set_fmu_state", &a, 1));
}
static fmi2Status model_free_state(fmi2Component c, fmi2FMUstate *s)
{
    (void)c;
    PyGILState_STATE g = py.PyGILState_Ensure();
    py_xdecref(*s);
    *s = NULL;
    py.PyGILState_Release(g);
    return fmi2OK;
}

/* the class's _fmu_state_to_bytes(state) (GIL held); a new reference or NULL */
static PyObject *state_bytes(Model *m, fmi2FMUstate s)
{
    PyObject *a = s, *r = call_method(m->cls, NULL, "_fmu_state_to_bytes", &a, 1);
    if (r && py.PyBytes_Size(r) < 0) py_xdecref(r), r = NULL;
    return r;
}
static fmi2Status model_state_size_gil(Model *m, fmi2FMUstate s, size_t *size)
{
    PyObject *b = state_bytes(m, s);
    if (b) *size = (size_t)py.PyBytes_Size(b);
    py_xdecref(b);
    return model_after(m, !b, "_fmu_state_to_bytes");
}
static fmi2Status model_state_size(fmi2Component c, fmi2FMUstate s, size_t *size) { GIL_CALL(model_state_size_gil(c, s, size)); }
static fmi2Status model_serialize_gil(Model *m, fmi2FMUstate s, fmi2Byte out[], size_t size)
{
    PyObject *b = state_bytes(m, s);
    int bad = !b || (size_t)py.PyBytes_Size(b) != size;
    if (!bad) memcpy(out, py.PyBytes_AsString(b), size);
    py_xdecref(b);
    return model_after(m, bad, "_fmu_state_to_bytes");
}
static fmi2Status model_serialize(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t size)
{
    GIL_CALL(model_serialize_gil(c, s, out, size));
}
static fmi2Status model_deserialize_gil(Model *m, const fmi2Byte in[], size_t size, fmi2FMUstate *s)
{
    PyObject *b = py.PyBytes_FromStringAndSize(in, (Py_ssize_t)size);
    PyObject *r = b ? call_method(m->cls, NULL, "_fmu_state_from_bytes", &b, 1) : NULL;
    py_xdecref(b);
    fmi2Status st = model_after(m, !r, "_fmu_state_from_bytes");
    if (r) *s = r;
    return st;
}
static fmi2Status model_deserialize(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *s)
{
    GIL_CALL(model_deserialize_gil(c, in, size, s));
}
#undef GIL_CALL

#include "lc_values.h"

#endif
