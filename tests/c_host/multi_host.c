/* multi_host: several FMUs (or one FMU several times) in one C process, for the compliance
 * tests of the one-interpreter-per-process rule and of thread-safe instantiation.
 *
 *     multi_host MODE STEPS FMU_DIR [FMU_DIR ...]
 *
 * Each FMU_DIR is an extracted FMI 2.0 co-simulation FMU; its modelIdentifier and GUID are read
 * from its modelDescription.xml and its binaries/linux64/<id>.so is dlopened (RTLD_LOCAL; the
 * same folder twice gives two instances of one binary).  Every instance is instantiated,
 * set up at t = 0, initialized and stepped STEPS times by 1 ms, then terminated and freed.
 *   MODE seq:     one after the other, each fully instantiated before the next, on the main thread;
 *   MODE threads: one thread per instance, all released at the same moment (a barrier) into
 *                 fmi2Instantiate, each then stepping its own instance;
 *   MODE seq+log, threads+log: the same with loggingOn (the FMUs' debug messages too).
 * Output, one line per instance, in argument order: "<i> <id> instantiate ok|null steps <n> worst
 * <STATUS>"; log messages on standard error as "[STATUS] instance category: message".
 * The exit status is 0 when every instance was instantiated and every call returned fmi2OK.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8

static const char *status_name(fmi2Status s)
{
    static const char *names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return (unsigned)s < 6 ? names[s] : "Invalid";
}

static pthread_mutex_t log_lock = PTHREAD_MUTEX_INITIALIZER;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, message);
    pthread_mutex_lock(&log_lock);
    fprintf(stderr, "[%s] %s %s: ", status_name(status), name ? name : "?", category ? category : "");
    vfprintf(stderr, message ? message : "", ap);
    fputc('\n', stderr);
    fflush(stderr);
    pthread_mutex_unlock(&log_lock);
    va_end(ap);
}

static void *alloc_mem(size_t n, size_t size) { return calloc(n, size); }
static const fmi2CallbackFunctions callbacks = {logger, alloc_mem, free, NULL, NULL};

typedef struct {
    char id[256], guid[256], uri[8192], name[300];
    fmi2InstantiateTYPE *Instantiate;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2DoStepTYPE *DoStep;
    fmi2TerminateTYPE *Terminate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2Component c;
    int steps_done;
    fmi2Status worst;
} Fmu;

static Fmu fmus[MAX_FMUS];
static int n_fmus, n_steps, logging_on;
static pthread_barrier_t barrier;

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "multi_host: ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(2);
}

/* the value of attribute `attr` (e.g. ` guid="`) in the text after `from` */
static void attribute(const char *xml, const char *from, const char *attr, char *out, size_t n)
{
    const char *p = strstr(xml, from);
    p = p ? strstr(p, attr) : NULL;
    if (!p) die("no %s in the modelDescription", attr);
    p += strlen(attr);
    const char *e = strchr(p, '"');
    if (!e || (size_t)(e - p) >= n) die("bad %s", attr);
    snprintf(out, n, "%.*s", (int)(e - p), p);
}

static void load(Fmu *f, const char *dir, int index)
{
    char path[4096], abs[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *x = fopen(path, "rb");
    if (!x) die("cannot read %s", path);
    static char xml[1 << 20];
    size_t len = fread(xml, 1, sizeof xml - 1, x);
    fclose(x);
    xml[len] = 0;
    attribute(xml, "<fmiModelDescription", " guid=\"", f->guid, sizeof f->guid);
    attribute(xml, "<CoSimulation", " modelIdentifier=\"", f->id, sizeof f->id);
    snprintf(f->name, sizeof f->name, "%s%d", f->id, index);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, f->id);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) die("dlopen %s: %s", path, dlerror());
#define SYM(name)                                                                                           \
    *(void **)(&f->name) = dlsym(h, "fmi2" #name);                                                           \
    if (!f->name) die("%s has no fmi2" #name, path)
    SYM(Instantiate); SYM(SetupExperiment); SYM(EnterInitializationMode); SYM(ExitInitializationMode);
    SYM(DoStep); SYM(Terminate); SYM(FreeInstance);
#undef SYM
    if (!realpath(dir, abs)) die("realpath %s", dir);
    snprintf(f->uri, sizeof f->uri, "file://%s/resources", abs); /* the tests' folders need no escaping */
}

static void worse(Fmu *f, fmi2Status s)
{
    if (s > f->worst) f->worst = s;
}

static void instantiate(Fmu *f)
{
    f->c = f->Instantiate(f->name, fmi2CoSimulation, f->guid, f->uri, &callbacks, fmi2False,
                          logging_on ? fmi2True : fmi2False);
}

static void run(Fmu *f)
{
    if (!f->c) return;
    worse(f, f->SetupExperiment(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    worse(f, f->EnterInitializationMode(f->c));
    worse(f, f->ExitInitializationMode(f->c));
    double t = 0.0;
    for (int k = 0; k < n_steps && f->worst <= fmi2Warning; k++, t += 0.001) {
        fmi2Status s = f->DoStep(f->c, t, 0.001, fmi2True);
        worse(f, s);
        if (s <= fmi2Warning) f->steps_done++;
    }
    worse(f, f->Terminate(f->c));
    f->FreeInstance(f->c);
}

static void *thread_main(void *arg)
{
    Fmu *f = arg;
    pthread_barrier_wait(&barrier);
    instantiate(f);
    run(f);
    return NULL;
}

int main(int argc, char **argv)
{
    if (argc < 4) die("usage: multi_host seq|threads STEPS FMU_DIR [FMU_DIR ...]");
    int threads = !strncmp(argv[1], "threads", 7);
    logging_on = strstr(argv[1], "+log") != NULL;
    if (!threads && strncmp(argv[1], "seq", 3)) die("MODE is seq or threads (+log), not %s", argv[1]);
    n_steps = atoi(argv[2]);
    n_fmus = argc - 3;
    if (n_fmus > MAX_FMUS) die("at most %d FMUs", MAX_FMUS);
    setvbuf(stdout, NULL, _IOLBF, 0);
    for (int i = 0; i < n_fmus; i++) load(&fmus[i], argv[3 + i], i);
    if (threads) {
        pthread_t t[MAX_FMUS];
        if (pthread_barrier_init(&barrier, NULL, (unsigned)n_fmus) != 0) die("pthread_barrier_init");
        for (int i = 0; i < n_fmus; i++)
            if (pthread_create(&t[i], NULL, thread_main, &fmus[i]) != 0) die("pthread_create");
        for (int i = 0; i < n_fmus; i++) pthread_join(t[i], NULL);
    } else {
        for (int i = 0; i < n_fmus; i++) instantiate(&fmus[i]); /* all alive at once */
        for (int i = 0; i < n_fmus; i++) run(&fmus[i]);
    }
    int ok = 1;
    for (int i = 0; i < n_fmus; i++) {
        Fmu *f = &fmus[i];
        printf("%d %s instantiate %s steps %d worst %s\n", i, f->id, f->c ? "ok" : "null", f->steps_done,
               status_name(f->worst));
        ok = ok && f->c && f->worst == fmi2OK && f->steps_done == n_steps;
    }
    return ok ? 0 : 1;
}
