/* Finding and starting a CPython (3.9 or newer) for the model, at the first fmi2Instantiate of
 * any of the project's FMUs in the process (lc_process.h: one start per process).
 *
 * The candidates, in this order (the first usable one is taken; each is logged, with why it
 * was taken or passed over):
 *   1. the interpreter already in the host process (Py_IsInitialized among the process's
 *      symbols: fmpy, any Python host, or one another FMU of the project started): the model
 *      runs in it, nothing is started; a libpython loaded but not initialised (a host linked
 *      against it) is started as below;
 *   2. the one named by the environment variable QUADRUPED_FMU_PYTHON: a python executable
 *      (its libpython is found by asking it: sysconfig's LIBDIR, MULTIARCH and INSTSONAME)
 *      or a libpython file; when set it must be usable, else fmi2Instantiate fails;
 *   3. the one named in the user's file $XDG_CONFIG_HOME/quadruped-fmu/python (default
 *      ~/.config/quadruped-fmu/python), an opt-in of the machine's user, outside every FMU;
 *   4. a search: python3 on PATH (the system's default path when PATH is unset, as under
 *      env -i), then libpython3.X in the system's library folders (/usr/lib/x86_64-linux-gnu,
 *      /usr/lib64, /usr/lib, /usr/local/lib), then pyenv's versions ($PYENV_ROOT, ~/.pyenv,
 *      the superuser's ~/.pyenv), then conda's environments ($CONDA_PREFIX, ~/miniconda3, ~/anaconda3,
 *      ~/miniforge3, ~/mambaforge, /opt/conda); in a folder the build's minor version
 *      (resources/python_runtime.txt holds the build's version, no path) first, then the newest.
 * A model that needs packages (LC_REQUIRED_MODULES in lc_model.h: the plant's pybullet and
 * numpy) takes only a candidate whose site-packages (or its venv's) hold them, and they must
 * import.  An executable in a venv brings the venv's site-packages (checked, then added).
 * When the interpreter is already running (1) and one of the project's FMUs started it, the
 * same order finds the site-packages of a CPython of the running minor version that hold the
 * model's packages, and adds them to the running interpreter's sys.path.
 * A started interpreter: isolated (the pre-initialization flags of python -I: the host's
 * PYTHON* variables and the user site are not read) and writing no .pyc, Py_SetPythonHome (the
 * prefix holding lib/python3.X/os.py), Py_InitializeEx(0) (no signal handlers), the normal
 * site import.
 *
 * Part of lc_loader.c (included once, after the instance and logging code). */
#ifndef LC_RUNTIME_H
#define LC_RUNTIME_H

#ifndef LC_REQUIRED_MODULES /* lc_model.h: {"pybullet", "numpy", 0} for the plant */
#define LC_REQUIRED_MODULES {0}
#endif
static const char *const REQUIRED_MODULES[] = LC_REQUIRED_MODULES;

#define LC_ENV_PYTHON "QUADRUPED_FMU_PYTHON"
#define LC_PROBE_END "lc-probe-end" /* the last line of a python executable's answer (from_exe) */
#define LC_MIN_MINOR 9
#define LC_MAX_MINOR 13 /* the newest minor version searched for by file name */

typedef struct {
    int present;
    char version[64]; /* the CPython version that built the FMU: its minor is searched first */
} Runtime;

typedef struct {
    char lib[PATH_MAX], home[PATH_MAX], exe[PATH_MAX];
    int minor;
    char env_site[4096]; /* an executable's environment's site-packages (a venv's), when not its base's */
    char sites[8192];    /* the site-packages folders that hold the required modules (has_required) */
    char why[160];       /* which rule found it */
} Candidate;

/* >= 0: only a candidate of this minor version counts (the site-packages search for an
 * interpreter already running, ensure_python) */
static int g_want_minor = -1;

static char g_tried[6144]; /* what was tried, for the failure message */
#define LC_MAX_SEEN 64
static char g_seen[LC_MAX_SEEN][PATH_MAX]; /* the libraries tried (real paths) */
static int g_n_seen;

__attribute__((format(printf, 1, 2))) static void tried(const char *fmt, ...)
{
    size_t l = strlen(g_tried);
    if (l + 8 >= sizeof g_tried) return;
    if (l) l += (size_t)snprintf(g_tried + l, sizeof g_tried - l, "; ");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g_tried + l, sizeof g_tried - l, fmt, ap);
    va_end(ap);
}

static char *read_text(const char *path, size_t max)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *buf = malloc(max + 1);
    if (!buf) {
        fclose(f);
        return NULL;
    }
    size_t n = fread(buf, 1, max, f);
    fclose(f);
    buf[n] = 0;
    return buf;
}

/* the next line of *text (NUL-terminated in place, without \r), NULL at the end */
static char *next_line(char **text)
{
    char *s = *text;
    if (!s || !*s) return NULL;
    char *e = strchr(s, '\n');
    if (e) *e = 0, *text = e + 1;
    else *text = s + strlen(s);
    size_t l = strlen(s);
    if (l && s[l - 1] == '\r') s[l - 1] = 0;
    return s;
}

static void read_runtime(const char *resources, Runtime *rt)
{
    char path[PATH_MAX + 64];
    memset(rt, 0, sizeof *rt);
    snprintf(path, sizeof path, "%s/%s", resources, LC_RUNTIME_FILE);
    char *text = read_text(path, 65536), *rest = text;
    if (!text) return;
    rt->present = 1;
    for (char *line; (line = next_line(&rest)) != NULL;) {
        char *eq = strchr(line, '=');
        if (line[0] == '#' || !eq) continue;
        *eq = 0;
        if (strcmp(line, "version") == 0) snprintf(rt->version, sizeof rt->version, "%s", eq + 1);
    }
    free(text);
}

static int minor_of(const char *version) /* "3.11.7 ..." -> 11, else -1 */
{
    int major = 0, minor = -1;
    return sscanf(version, "%d.%d", &major, &minor) == 2 && major == 3 ? minor : -1;
}

static void dirname_of(char *p)
{
    char *s = strrchr(p, '/');
#ifdef _WIN32
    char *b = strrchr(p, '\\');
    if (b > s) s = b;
#endif
    if (s && s != p) *s = 0;
    else if (s) s[1] = 0;
}

static const char *base_name(const char *p)
{
    const char *s = strrchr(p, '/');
#ifdef _WIN32
    const char *b = strrchr(p, '\\');
    if (b > s) s = b;
#endif
    return s ? s + 1 : p;
}

/* ---------------------------------------------------------------- packages */
/* module `mod` for CPython 3.<minor> in folder `dir`: a package, a module, or an extension
 * built for that version (mod.cpython-3X-<platform>.so, mod.abi3.so, mod.so; .pyd on Windows) */
static int has_module(const char *dir, const char *mod, int minor)
{
    char p[PATH_MAX + 300];
    snprintf(p, sizeof p, "%s/%s/__init__.py", dir, mod);
    if (lc_is_file(p)) return 1;
    snprintf(p, sizeof p, "%s/%s.py", dir, mod);
    if (lc_is_file(p)) return 1;
#if defined(_WIN32)
    const char *const ext[] = {".cp3%d-win_amd64.pyd", ".pyd"};
#elif defined(__APPLE__)
    const char *const ext[] = {".cpython-3%d-darwin.so", ".abi3.so", ".so"};
#elif defined(__aarch64__)
    const char *const ext[] = {".cpython-3%d-aarch64-linux-gnu.so", ".abi3.so", ".so"};
#else
    const char *const ext[] = {".cpython-3%d-x86_64-linux-gnu.so", ".abi3.so", ".so"};
#endif
    for (size_t i = 0; i < sizeof ext / sizeof ext[0]; i++) {
        char suffix[64];
        snprintf(suffix, sizeof suffix, ext[i], minor);
        snprintf(p, sizeof p, "%s/%s%s", dir, mod, suffix);
        if (lc_is_file(p)) return 1;
    }
    return 0;
}

/* The folders of a path list ("a:b:c") into dirs[0..max); their number. */
static int split_dirs(const char *list, char (*dirs)[PATH_MAX], int max)
{
    int n = 0;
    for (const char *s = list, *e; s && *s && n < max; s = e ? e + 1 : NULL) {
        e = strchr(s, LC_PATH_SEP);
        size_t l = e ? (size_t)(e - s) : strlen(s);
        if (l && l < PATH_MAX) snprintf(dirs[n++], PATH_MAX, "%.*s", (int)l, s);
    }
    return n;
}

/* Whether the candidate's site-packages (its own and its environment's) hold every required
 * module; the first one missing into `missing`, the folders that hold them into k->sites. */
static int has_required(Candidate *k, char *missing, size_t n)
{
    k->sites[0] = 0;
    if (!REQUIRED_MODULES[0]) return 1;
    char dirs[16][PATH_MAX];
    int nd = 0;
    const char *own[] = {"%s/lib/python3.%d/site-packages", "%s/lib/python3.%d/dist-packages",
                         "%s/local/lib/python3.%d/dist-packages", "%s/lib/python3/dist-packages"};
    nd += split_dirs(k->env_site, dirs + nd, 16 - nd);
    for (int i = 0; i < 4; i++) snprintf(dirs[nd++], PATH_MAX, own[i], k->home, k->minor);
    for (int m = 0; REQUIRED_MODULES[m]; m++) {
        int found = 0;
        for (int d = 0; d < nd && !found; d++)
            if ((found = has_module(dirs[d], REQUIRED_MODULES[m], k->minor)) && !strstr(k->sites, dirs[d])) {
                size_t l = strlen(k->sites);
                snprintf(k->sites + l, sizeof k->sites - l, l ? "%c%s" : "%.0d%s", l ? LC_PATH_SEP : 0, dirs[d]);
            }
        if (!found) {
            snprintf(missing, n, "%s", REQUIRED_MODULES[m]);
            return 0;
        }
    }
    return 1;
}

/* ---------------------------------------------------------------- candidates */
/* A libpython file: its minor version (from its name) and home (the prefix holding
 * lib/python3.X/os.py, up to three folders above it); 0 if usable. */
static int from_lib(Candidate *k, const char *lib, const char *why)
{
    memset(k, 0, sizeof *k);
    snprintf(k->lib, sizeof k->lib, "%s", lib);
    snprintf(k->why, sizeof k->why, "%s", why);
    if (!lc_is_file(lib)) {
        tried("%s: %s does not exist", why, lib);
        return -1;
    }
    char real[PATH_MAX];
    if (lc_realpath(lib, real) == 0) { /* the same library again (a symlink, /bin = /usr/bin): tried once */
        for (int i = 0; i < g_n_seen; i++)
            if (strcmp(g_seen[i], real) == 0) return -1;
        if (g_n_seen < LC_MAX_SEEN) snprintf(g_seen[g_n_seen++], PATH_MAX, "%s", real);
    }
    const char *base = base_name(lib);
    if (sscanf(base, "libpython3.%d", &k->minor) != 1 && sscanf(base, "python3%d.dll", &k->minor) != 1) {
        tried("%s: %s is not named like a CPython 3 library (libpython3.X)", why, lib);
        return -1;
    }
    if (k->minor < LC_MIN_MINOR) {
        tried("%s: %s is CPython 3.%d; 3.%d or newer is needed", why, lib, k->minor, LC_MIN_MINOR);
        return -1;
    }
    char dir[PATH_MAX], landmark[PATH_MAX + 64];
    snprintf(dir, sizeof dir, "%s", lib);
    for (int up = 0; up < 3; up++) {
        dirname_of(dir);
#ifdef _WIN32
        snprintf(landmark, sizeof landmark, "%s/Lib/os.py", dir);
#else
        snprintf(landmark, sizeof landmark, "%s/lib/python3.%d/os.py", dir, k->minor);
#endif
        if (lc_is_file(landmark)) {
            snprintf(k->home, sizeof k->home, "%s", dir);
            snprintf(landmark, sizeof landmark, "%s/bin/python3.%d", dir, k->minor);
            if (lc_is_file(landmark)) snprintf(k->exe, sizeof k->exe, "%s", landmark);
            return 0;
        }
    }
    tried("%s: no standard library (lib/python3.%d/os.py) above %s", why, k->minor, lib);
    return -1;
}

/* A python executable: asked (isolated, -I; site on, which sets a venv's prefix) for its libpython,
 * prefix and site-packages. */
static int from_exe(Candidate *k, const char *exe, const char *why)
{
    memset(k, 0, sizeof *k);
    if (!lc_is_file(exe)) {
        tried("%s: %s does not exist", why, exe);
        return -1;
    }
#ifdef _WIN32
    tried("%s: %s: asking an executable is not implemented on Windows (name its python3X.dll)", why, exe);
    return -1;
#else
    if (strchr(exe, '\'')) {
        tried("%s: %s: a quote in the path", why, exe);
        return -1;
    }
    char cmd[PATH_MAX + 400];
    snprintf(cmd, sizeof cmd, "'%s' -I -c \"import sys, sysconfig; v = sysconfig.get_config_var; "
             "print(sys.version_info[1]); print(sys.base_prefix); print(v('LIBDIR') or ''); "
             "print(v('MULTIARCH') or ''); print(v('INSTSONAME') or ''); print(v('LDLIBRARY') or ''); "
             "p = sysconfig.get_paths(); print(sys.prefix); print(p['purelib']); print(p['platlib']); "
             "print('" LC_PROBE_END "')\" 2>/dev/null", exe);
    FILE *p = lc_popen(cmd, "r");
    char out[4 * PATH_MAX] = "";
    size_t n = p ? fread(out, 1, sizeof out - 1, p) : 0;
    out[n] = 0;
    errno = 0;
    int rc = p ? lc_pclose(p) : -1;
    /* A host that ignores SIGCHLD (or sets SA_NOCLDWAIT) has its children reaped by the kernel:
     * pclose cannot get the status (-1, ECHILD).  The answer is then judged by its last line. */
    if (rc == -1 && errno == ECHILD) rc = 0;
    char *rest = out, *f[10] = {0};
    for (int i = 0; i < 10; i++) f[i] = next_line(&rest);
    if (rc != 0 || !f[9] || strcmp(f[9], LC_PROBE_END) != 0) {
        tried("%s: %s did not answer as a CPython 3 (exit status %d)", why, exe, rc);
        return -1;
    }
    const char *names[] = {f[4], f[5]};
    char lib[PATH_MAX * 2 + 64] = "";
    for (int i = 0; i < 2 && !lib[0]; i++) {
        if (!*names[i] || !(strstr(names[i], ".so") || strstr(names[i], ".dylib"))) continue;
        snprintf(lib, sizeof lib, "%s/%s", f[2], names[i]);
        if (!lc_is_file(lib)) snprintf(lib, sizeof lib, "%s/%s/%s", f[2], f[3], names[i]);
        if (!lc_is_file(lib)) lib[0] = 0;
    }
    if (!lib[0]) {
        tried("%s: %s (CPython 3.%s) has no shared libpython (%s in %s)", why, exe, f[0], f[4], f[2]);
        return -1;
    }
    char label[200];
    snprintf(label, sizeof label, "%s (%s)", why, exe);
    if (from_lib(k, lib, label) != 0) return -1;
    snprintf(k->home, sizeof k->home, "%s", f[1]);
    snprintf(k->exe, sizeof k->exe, "%s", exe);
    if (strcmp(f[6], f[1]) != 0) /* a venv: its own site-packages */
        snprintf(k->env_site, sizeof k->env_site, strcmp(f[7], f[8]) ? "%s%c%s" : "%s", f[7], LC_PATH_SEP, f[8]);
    return 0;
#endif
}

static int looks_like_lib(const char *p)
{
    const char *base = base_name(p);
    return strstr(base, "libpython") || strstr(base, ".so") || strstr(base, ".dylib") || strstr(base, ".dll");
}

/* minors in the order a folder is searched: the build's first, then the newest */
static int minor_order(const Runtime *rt, int out[])
{
    int n = 0, b = rt->present ? minor_of(rt->version) : -1;
    if (b >= LC_MIN_MINOR) out[n++] = b;
    for (int x = LC_MAX_MINOR; x >= LC_MIN_MINOR; x--)
        if (x != b) out[n++] = x;
    return n;
}

/* take k if it is usable and holds the required modules (and is of g_want_minor, if set) */
static int accept(Candidate *k, const Runtime *rt, int found)
{
    (void)rt;
    if (found != 0) return 0;
    if (g_want_minor >= 0 && k->minor != g_want_minor) {
        tried("%s: CPython 3.%d at %s, not the running 3.%d", k->why, k->minor, k->home, g_want_minor);
        return 0;
    }
    char missing[64];
    if (!has_required(k, missing, sizeof missing)) {
        tried("%s: CPython 3.%d at %s has no %s in its site-packages", k->why, k->minor, k->home, missing);
        return 0;
    }
    return 1;
}

static int search_lib_dir(Candidate *k, const Runtime *rt, const char *dir, const char *why)
{
    int order[16], n = minor_order(rt, order);
    char lib[PATH_MAX + 64];
    for (int i = 0; i < n; i++) {
#ifdef _WIN32
        snprintf(lib, sizeof lib, "%s/python3%d.dll", dir, order[i]);
#else
        snprintf(lib, sizeof lib, "%s/libpython3.%d" LC_LIB_EXT, dir, order[i]);
#endif
        if (lc_is_file(lib) && accept(k, rt, from_lib(k, lib, why))) return 1;
    }
    return 0;
}

/* root/<each entry>/lib (pyenv's versions/, conda's envs/), the build's minor first, then the newest */
static int search_versions(Candidate *k, const Runtime *rt, const char *root, const char *why)
{
    static char names[256][256];
    int n = lc_list_dir(root, names, 256), order[16], no = minor_order(rt, order);
    char dir[PATH_MAX + 300];
    for (int o = 0; o < no; o++)
        for (int i = n - 1; i >= 0; i--) {
            char prefix[16];
            snprintf(prefix, sizeof prefix, "3.%d", order[o]);
            size_t l = strlen(prefix);
            int is_version = names[i][0] == '3' && names[i][1] == '.'; /* pyenv's 3.12.1, 3.13.0t, ... */
            int this_minor = strncmp(names[i], prefix, l) == 0 && !(names[i][l] >= '0' && names[i][l] <= '9');
            if (is_version ? !this_minor : o > 0) continue; /* a named env (conda): once, in the first pass */
            snprintf(dir, sizeof dir, "%s/%s/lib", root, names[i]);
            if (search_lib_dir(k, rt, dir, why)) return 1;
        }
    return 0;
}

static int search(Candidate *k, const Runtime *rt)
{
    /* python3 on PATH; without PATH the system's default path */
    const char *path = getenv("PATH");
    char dirs[8192];
    snprintf(dirs, sizeof dirs, "%s", path && *path ? path : "/usr/local/bin:/usr/bin:/bin");
    for (char *s = dirs, *e; s && *s; s = e) {
        e = strchr(s, LC_PATH_SEP);
        if (e) *e++ = 0;
        char exe[PATH_MAX + 16];
        snprintf(exe, sizeof exe, "%s/python3", s);
        if (lc_is_file(exe) && accept(k, rt, from_exe(k, exe, path && *path ? "python3 on PATH"
                                                                         : "python3 on the default path")))
            return 1;
    }
    static const char *const system_dirs[] = {"/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib",
                                              "/opt/homebrew/lib", 0};
    for (int i = 0; system_dirs[i]; i++)
        if (search_lib_dir(k, rt, system_dirs[i], "the system's libraries")) return 1;
    const char *home = lc_home_dir(), *env;
    char root[PATH_MAX + 64];
    if ((env = getenv("PYENV_ROOT")) && *env) {
        snprintf(root, sizeof root, "%s/versions", env);
        if (search_versions(k, rt, root, "pyenv ($PYENV_ROOT)")) return 1;
    }
    if (home) {
        snprintf(root, sizeof root, "%s/.pyenv/versions", home);
        if (search_versions(k, rt, root, "pyenv (~/.pyenv)")) return 1;
    }
    const char *root_home = lc_root_home(); /* the superuser's pyenv, for a host run as another user */
    if (root_home && (!home || strcmp(home, root_home) != 0)) {
        snprintf(root, sizeof root, "%s/.pyenv/versions", root_home);
        if (search_versions(k, rt, root, "pyenv (the superuser's ~/.pyenv)")) return 1;
    }
    if ((env = getenv("CONDA_PREFIX")) && *env) {
        snprintf(root, sizeof root, "%s/lib", env);
        if (search_lib_dir(k, rt, root, "conda ($CONDA_PREFIX)")) return 1;
    }
    static const char *const conda[] = {"miniconda3", "anaconda3", "miniforge3", "mambaforge", 0};
    for (int i = 0; conda[i] && home; i++) {
        snprintf(root, sizeof root, "%s/%s/lib", home, conda[i]);
        if (search_lib_dir(k, rt, root, "conda (~)")) return 1;
        snprintf(root, sizeof root, "%s/%s/envs", home, conda[i]);
        if (search_versions(k, rt, root, "conda (~, an env)")) return 1;
    }
    if (search_lib_dir(k, rt, "/opt/conda/lib", "conda (/opt/conda)")) return 1;
    if (search_versions(k, rt, "/opt/conda/envs", "conda (/opt/conda, an env)")) return 1;
    tried("the search (python3 on PATH, the system's libraries, pyenv, conda) found no other CPython 3.%d+",
          LC_MIN_MINOR);
    return 0;
}

/* The opt-in local choice of the machine's user: the first line of
 * $XDG_CONFIG_HOME/quadruped-fmu/python (default ~/.config/quadruped-fmu/python), a python
 * executable or a libpython file.  Outside every FMU: `cosim build --remember-python` writes it. */
static int user_named_python(char *out, size_t n, char *file, size_t nf)
{
    const char *xdg = getenv("XDG_CONFIG_HOME"), *home = lc_home_dir();
    if (xdg && *xdg) snprintf(file, nf, "%s/quadruped-fmu/python", xdg);
    else if (home) snprintf(file, nf, "%s/.config/quadruped-fmu/python", home);
    else return 0;
    char *text = read_text(file, PATH_MAX), *rest = text, *line = text ? next_line(&rest) : NULL;
    int ok = line && *line;
    if (ok) snprintf(out, n, "%s", line);
    free(text);
    return ok;
}

/* The interpreter to start, in the documented order; 0 if found. */
static int find_runtime(const Runtime *rt, Candidate *k, int *env_failed)
{
    *env_failed = 0;
    const char *env = getenv(LC_ENV_PYTHON);
    if (env && *env) {
        int found = looks_like_lib(env) ? from_lib(k, env, LC_ENV_PYTHON) : from_exe(k, env, LC_ENV_PYTHON);
        if (accept(k, rt, found)) return 0;
        *env_failed = 1; /* named, but unusable: not replaced by another */
        return -1;
    }
    char named[PATH_MAX], file[PATH_MAX + 64];
    if (user_named_python(named, sizeof named, file, sizeof file)) {
        char why[PATH_MAX + 96];
        snprintf(why, sizeof why, "the interpreter named in %s", file);
        int found = looks_like_lib(named) ? from_lib(k, named, why) : from_exe(k, named, why);
        if (accept(k, rt, found)) return 0;
    }
    return search(k, rt) ? 0 : -1;
}

/* ---------------------------------------------------------------- starting it */
static void *process_lookup(void *h, const char *name) { return (void)h, lc_process_sym(name); }
static void *lib_lookup(void *h, const char *name) { return lc_dlsym(h, name); }

/* The Python exception (cleared) as text. */
static void py_exception_text(char *out, size_t n)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.PyErr_Fetch(&type, &value, &tb);
    PyObject *r = value ? py.PyObject_Repr(value) : type ? py.PyObject_Repr(type) : NULL;
    py_text(r, out, n);
    if (!out[0]) snprintf(out, n, "(an exception without a message)");
    py_xdecref(r), py_xdecref(type), py_xdecref(value), py_xdecref(tb);
    if (py.PyErr_Occurred()) py.PyErr_Clear();
}

/* Call site.addsitedir(d) for each existing folder of a path list (GIL held). */
static void add_site_dirs(const char *list)
{
    PyObject *site = py.PyImport_ImportModule("site");
    PyObject *add = site ? py.PyObject_GetAttrString(site, "addsitedir") : NULL;
    char dirs[16][PATH_MAX];
    for (int i = 0, n = split_dirs(list, dirs, 16); add && i < n; i++) {
        if (!lc_is_dir(dirs[i])) continue;
        PyObject *args = py.PyTuple_New(1);
        if (!args) break;
        py.PyTuple_SetItem(args, 0, py.PyUnicode_FromString(dirs[i]));
        py_xdecref(py.PyObject_CallObject(add, args));
        py.Py_DecRef(args);
    }
    if (py.PyErr_Occurred()) py.PyErr_Clear();
    py_xdecref(add), py_xdecref(site);
}

/* Import a module with the process's standard output and error (file descriptors 1 and 2) on
 * the null device: an extension that prints from C when imported (pybullet: its build time)
 * writes nothing into the host's output.  A failure is reported by the exception.  GIL held. */
static PyObject *import_quietly(const char *name)
{
#ifdef _WIN32
    return py.PyImport_ImportModule(name);
#else
    fflush(stdout), fflush(stderr);
    int saved[2] = {dup(1), dup(2)}, null = open("/dev/null", O_WRONLY);
    for (int i = 0; i < 2; i++)
        if (saved[i] >= 0 && null >= 0) dup2(null, i + 1);
    if (null >= 0) close(null);
    PyObject *mod = py.PyImport_ImportModule(name);
    fflush(stdout), fflush(stderr); /* what the import left in the C library's buffers goes there too */
    for (int i = 0; i < 2; i++)
        if (saved[i] >= 0) {
            dup2(saved[i], i + 1);
            close(saved[i]);
        }
    return mod;
#endif
}

/* Import each required module (GIL held); 0 if all import, else the failure in `why`. */
static int import_required(char *why, size_t n)
{
    for (int m = 0; REQUIRED_MODULES[m]; m++) {
        PyObject *mod = import_quietly(REQUIRED_MODULES[m]);
        if (!mod) {
            char text[1024];
            py_exception_text(text, sizeof text);
            snprintf(why, n, "%s does not import: %s", REQUIRED_MODULES[m], text);
            return -1;
        }
        py.Py_DecRef(mod);
    }
    return 0;
}

/* Load and initialise the candidate; 0 on success, else the reason in `why`. */
static int start_python(const Candidate *k, const Runtime *rt, char *why, size_t n)
{
    lc_lib h = lc_dlopen(k->lib);
    if (!h) {
        snprintf(why, n, "cannot load %s: %s", k->lib, lc_dlerror());
        return -1;
    }
    const char *missing = py_load_api(lib_lookup, h);
    if (missing) {
        snprintf(why, n, "%s lacks %s: not a CPython 3.%d+ library", k->lib, missing, LC_MIN_MINOR);
        return -1;
    }
    if (!py.Py_IsInitialized()) {
        static wchar_t *home, *exe; /* kept: Py_SetPythonHome and Py_SetProgramName keep the pointers */
        home = py.Py_DecodeLocale(k->home, NULL);
        if (home && py.Py_SetPythonHome) py.Py_SetPythonHome(home);
        if (k->exe[0] && (exe = py.Py_DecodeLocale(k->exe, NULL)) && py.Py_SetProgramName) py.Py_SetProgramName(exe);
        /* isolated (as python -I): the host's PYTHON* variables and the user site are not used,
         * and no .pyc is written (into the unpacked FMU's resources, among others) */
        if (py.isolated_flag) *py.isolated_flag = 1;
        if (py.ignore_environment_flag) *py.ignore_environment_flag = 1;
        if (py.no_user_site_flag) *py.no_user_site_flag = 1;
        if (py.dont_write_bytecode_flag) *py.dont_write_bytecode_flag = 1;
        py.Py_InitializeEx(0); /* no signal handlers: they are the host's */
        if (!py.Py_IsInitialized()) {
            snprintf(why, n, "Py_InitializeEx of %s failed", k->lib);
            return -1;
        }
        add_site_dirs(k->env_site);
        add_site_dirs(k->sites);
        int bad = import_required(why, n);
        py.PyEval_SaveThread(); /* the calls take the GIL with PyGILState_Ensure */
        return bad;
    }
    return 0;
}

static const char *required_list(void)
{
    static char text[256];
    text[0] = 0;
    for (int m = 0; REQUIRED_MODULES[m]; m++)
        snprintf(text + strlen(text), sizeof text - strlen(text), "%s%s", m ? " and " : "", REQUIRED_MODULES[m]);
    return text;
}

#endif
