/* One interpreter start per process, shared by every FMU binary of the project in it.
 *
 * Each binary (LegController.so, QuadrupedPlant.so, Coordination.so, LegController3.so) exports
 * a small record, LC_REGISTRY_SYMBOL, holding a lock and what was started.  The process's
 * record is the one of the first loaded binary that has one: the loaded objects are listed in
 * load order (dl_iterate_phdr), each looked up by its own handle (dlopen RTLD_NOLOAD, dlsym
 * on that handle), so no symbol is put into the host's global namespace, whatever RTLD_LOCAL
 * or RTLD_GLOBAL the host used.  The binaries are linked -z nodelete: a record never goes
 * away, and every binary of the process finds the same one.  The lock is held for the whole
 * of finding, starting and checking the interpreter, so two FMUs instantiated at the same
 * moment on two threads start it once, and the second one sees a finished start.
 *
 * The record holds only plain data (a mutex with a static initializer, numbers and text), so
 * it is valid as soon as the binary is mapped.  On other platforms than glibc Linux the
 * binary uses its own record (compile-checked only; see lc_platform.h).
 *
 * Part of lc_loader.c (included once). */
#ifndef LC_PROCESS_H
#define LC_PROCESS_H

#define LC_REGISTRY_SYMBOL "lc_process_registry_v1"
#define LC_REGISTRY_VERSION 1u

typedef struct {
    uint32_t size;      /* sizeof(LcRegistry) of the binary that owns it: a layout check */
    uint32_t layout;    /* LC_REGISTRY_VERSION */
    lc_mutex lock;      /* held while an interpreter is found, started or checked */
    int started;        /* 1: one of the project's binaries started the running interpreter */
    int minor;          /* its CPython minor version */
    char starter[64];   /* the modelIdentifier whose fmi2Instantiate started it */
    char version[64];   /* its Py_GetVersion(), first word */
    char lib[PATH_MAX]; /* its libpython */
    char home[PATH_MAX];
    char sites[8192];   /* the site-packages folders the binaries added to it, LC_PATH_SEP-separated */
} LcRegistry;

LC_EXPORT LcRegistry lc_process_registry_v1 = {sizeof(LcRegistry), LC_REGISTRY_VERSION, LC_MUTEX_INIT, 0, 0,
                                               "", "", "", "", ""};

#if defined(__linux__) && defined(__GLIBC__)
#include <link.h>

typedef struct {
    int n, cap;
    char **names;
} LcObjects;

/* dl_iterate_phdr's callback: only copies the names (a dlopen here, under the loader's list
 * lock, could deadlock with a dlopen on another thread) */
static int lc_collect_object(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    LcObjects *o = data;
    if (!info->dlpi_name || !info->dlpi_name[0]) return 0;
    if (o->n == o->cap) {
        int cap = 2 * o->cap + 32;
        char **names = realloc(o->names, (size_t)cap * sizeof *names);
        if (!names) return 1;
        o->names = names, o->cap = cap;
    }
    if ((o->names[o->n] = strdup(info->dlpi_name)) != NULL) o->n++;
    return 0;
}

/* The process's record: the first loaded object's that has one of this layout. */
static LcRegistry *lc_find_registry(void)
{
    LcObjects objects = {0, 0, NULL};
    LcRegistry *found = NULL;
    dl_iterate_phdr(lc_collect_object, &objects);
    for (int i = 0; i < objects.n; i++) {
        void *h = found ? NULL : dlopen(objects.names[i], RTLD_LAZY | RTLD_NOLOAD);
        if (h) {
            LcRegistry *r = dlsym(h, LC_REGISTRY_SYMBOL);
            if (r && r->size == sizeof(LcRegistry) && r->layout == LC_REGISTRY_VERSION) found = r;
            dlclose(h); /* only the reference RTLD_NOLOAD took; the object stays */
        }
        free(objects.names[i]);
    }
    free(objects.names);
    return found ? found : &lc_process_registry_v1;
}
#else
static LcRegistry *lc_find_registry(void) { return &lc_process_registry_v1; }
#endif

#endif
