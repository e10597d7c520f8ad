/* fmi2_host: a small FMI 2.0 co-simulation importer in C, for the compliance tests.
 *
 *     fmi2_host FMU_DIR SCRIPT        (SCRIPT "-" reads standard input)
 *
 * FMU_DIR is an extracted FMU; the host dlopens FMU_DIR/binaries/linux64/<id>.so (the model
 * identifier is the first word of the script's "load" command) and runs the script, one
 * command per line; every command prints one line on standard output:
 *
 *     load ID                          -> load ok
 *     instantiate I NAME GUID LOG [me] -> instantiate ok|null      (I: instance slot 0..7;
 *                                         NAME "-" is the empty string; "me": fmi2ModelExchange)
 *     setup I T0 [TSTOP]               -> setup STATUS            (TSTOP: stopTimeDefined)
 *     enter I | exit I | terminate I | reset I
 *     set_real I VR X [VR X ...]       (X parsed with strtod: nan, inf accepted)
 *     set_bool I VR B [VR B ...]
 *     set_int I VR N
 *     get_real I VR [VR ...]           -> get_real STATUS x1 x2 ...  (%.17g)
 *     get_bool I VR [VR ...]           -> get_bool STATUS b1 b2 ...
 *     get_int I VR
 *     step I T H                       -> step STATUS
 *     debug_logging I ON [CATEGORY ...]
 *     get_state I S | set_state I S | free_state I S       (S: state slot 0..7)
 *     serialize I S FILE [EXTRA] | deserialize I S FILE   (EXTRA: a buffer EXTRA bytes larger than
 *                                         fmi2SerializedFMUstateSize's, all of it written to FILE)
 *     last_successful_time I           -> last_successful_time STATUS t
 *     free I                           -> free ok
 *     cycles N WARMUP GUID VR X ...    -> N x (instantiate, setup, enter, set_real, exit, 10 steps,
 *                                         free); prints the resident set size from /proc/self/statm
 *     rss                              -> rss KB
 *     grid I T0 H TSTOP                -> grid steps N ok A warning B discard C error D last_h X
 *                                         doSteps as a host with an accumulated time grid does
 *                                         (t += h_k, h_k = min(H, TSTOP - t), until t >= TSTOP), stopping
 *                                         at the first status worse than Warning
 *     python_init LIBPYTHON            -> python_init ok   (this host has its own interpreter, as a
 *                                         Python host does: dlopen RTLD_GLOBAL, Py_InitializeEx(0))
 *     python_finalize                  -> python_finalize ok (Py_FinalizeEx: later FMI calls must not
 *                                         reach Python; the FMUs are not freed first)
 *     thread_begin ... thread_end      -> the commands in between run on a new thread (one pthread,
 *                                         started at thread_end and joined), then thread_end ok
 *     resource_uri URI                 -> resource_uri ok (the fmuResourceLocation of the next
 *                                         instantiations, instead of the file: URI of FMU_DIR/resources)
 *     ignore_sigchld                   -> ignore_sigchld ok (SIGCHLD set to SIG_IGN, as some servers do:
 *                                         the kernel then reaps the children, nobody gets their status)
 *     py_thread_state                  -> py_thread_state yes|no|nopython: whether the calling thread
 *                                         has a Python thread state (PyGILState_GetThisThreadState)
 * STATUS is OK, Warning, Discard, Error, Fatal or Pending.  Log messages go to standard error as
 * "[STATUS] instance category: message".  Compiled against the official FMI 2.0 headers.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define NSLOT 8
#define MAXARG 512

static const char *status_name(fmi2Status s)
{
    static const char *names[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return (unsigned)s < 6 ? names[s] : "Invalid";
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s] %s %s: ", status_name(status), name ? name : "?", category ? category : "");
    vfprintf(stderr, message ? message : "", ap);
    fputc('\n', stderr);
    va_end(ap);
    fflush(stderr);
}

static void *alloc_mem(size_t n, size_t size) { return calloc(n, size); }

static const fmi2CallbackFunctions callbacks = {logger, alloc_mem, free, NULL, NULL};

static struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2SetRealTYPE *SetReal;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2GetRealTYPE *GetReal;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2DoStepTYPE *DoStep;
    fmi2SetDebugLoggingTYPE *SetDebugLogging;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2GetVersionTYPE *GetVersion;
    fmi2GetTypesPlatformTYPE *GetTypesPlatform;
} F;

static fmi2Component inst[NSLOT];
static fmi2FMUstate states[NSLOT];
static char resource_uri[8192];
static const char *fmu_dir;

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "fmi2_host: ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(2);
}

static void load(const char *id)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", fmu_dir, id);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) die("dlopen %s: %s", path, dlerror());
#define SYM(name)                                                                                           \
    *(void **)(&F.name) = dlsym(h, "fmi2" #name);                                                            \
    if (!F.name) die("%s has no fmi2" #name, path)
    SYM(Instantiate); SYM(FreeInstance); SYM(SetupExperiment); SYM(EnterInitializationMode);
    SYM(ExitInitializationMode); SYM(Terminate); SYM(Reset); SYM(SetReal); SYM(SetBoolean); SYM(SetInteger);
    SYM(GetReal); SYM(GetBoolean); SYM(GetInteger); SYM(DoStep); SYM(SetDebugLogging); SYM(GetFMUstate);
    SYM(SetFMUstate); SYM(FreeFMUstate); SYM(SerializedFMUstateSize); SYM(SerializeFMUstate);
    SYM(DeSerializeFMUstate); SYM(GetRealStatus); SYM(GetVersion); SYM(GetTypesPlatform);
#undef SYM
    if (strcmp(F.GetVersion(), fmi2Version) != 0 || strcmp(F.GetTypesPlatform(), fmi2TypesPlatform) != 0)
        die("version %s / platform %s", F.GetVersion(), F.GetTypesPlatform());
    /* file:// URI of FMU_DIR/resources, percent-encoding what is not unreserved */
    char abs[4096];
    if (!realpath(fmu_dir, abs)) die("realpath %s", fmu_dir);
    size_t k = (size_t)snprintf(resource_uri, sizeof resource_uri, "file://");
    for (const unsigned char *p = (const unsigned char *)abs; *p && k + 4 < sizeof resource_uri; p++) {
        if (strchr("/-._~", *p) || (*p >= '0' && *p <= '9') || ((*p | 32) >= 'a' && (*p | 32) <= 'z'))
            resource_uri[k++] = (char)*p;
        else
            k += (size_t)snprintf(resource_uri + k, 4, "%%%02X", *p);
    }
    snprintf(resource_uri + k, sizeof resource_uri - k, "/resources");
    printf("load ok\n");
}

static long rss_kb(void)
{
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f) return -1;
    if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = -1;
    fclose(f);
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

static int slot(const char *s)
{
    int i = atoi(s);
    if (i < 0 || i >= NSLOT) die("bad slot %s", s);
    return i;
}

static void print_status(const char *cmd, fmi2Status s) { printf("%s %s\n", cmd, status_name(s)); }

static void run_cycles(int argc, char **argv)
{
    /* cycles N WARMUP GUID VR X ... */
    if (argc < 4) die("cycles N WARMUP GUID [VR X ...]");
    int n = atoi(argv[1]), warm = atoi(argv[2]);
    const char *guid = argv[3];
    int nset = (argc - 4) / 2;
    fmi2ValueReference vr[MAXARG];
    fmi2Real x[MAXARG];
    for (int i = 0; i < nset; i++) {
        vr[i] = (fmi2ValueReference)strtoul(argv[4 + 2 * i], NULL, 10);
        x[i] = strtod(argv[5 + 2 * i], NULL);
    }
    long rss_warm = rss_kb(), worst = fmi2OK;
    for (int i = 0; i < n; i++) {
        if (i == warm) rss_warm = rss_kb();
        fmi2Component c = F.Instantiate("cycle", fmi2CoSimulation, guid, resource_uri, &callbacks, fmi2False, fmi2False);
        if (!c) die("cycle %d: instantiate returned NULL", i);
        fmi2Status s = F.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        if (s > worst) worst = s;
        s = F.EnterInitializationMode(c);
        if (s > worst) worst = s;
        if (nset) {
            s = F.SetReal(c, vr, (size_t)nset, x);
            if (s > worst) worst = s;
        }
        s = F.ExitInitializationMode(c);
        if (s > worst) worst = s;
        for (int k = 0; k < 10; k++) {
            s = F.DoStep(c, k * 0.001, 0.001, fmi2True);
            if (s > worst) worst = s;
        }
        F.FreeInstance(c);
        if ((i + 1) % 100 == 0) printf("cycle %d rss_kb %ld\n", i + 1, rss_kb());
    }
    printf("cycles %d worst %s rss_kb_after_warmup %ld rss_kb_end %ld\n", n, status_name((fmi2Status)worst),
           rss_warm, rss_kb());
}

static void *libpython;

static void python_init(const char *lib)
{
    libpython = dlopen(lib, RTLD_NOW | RTLD_GLOBAL);
    if (!libpython) die("dlopen %s: %s", lib, dlerror());
    void (*init)(int) = (void (*)(int))dlsym(libpython, "Py_InitializeEx");
    void *(*save)(void) = (void *(*)(void))dlsym(libpython, "PyEval_SaveThread");
    if (!init || !save) die("%s is not a libpython", lib);
    init(0);
    save(); /* release the GIL, as a Python host calling into C does */
    printf("python_init ok\n");
}

static void python_finalize(void)
{
    if (!libpython) die("python_finalize before python_init");
    int (*ensure)(void) = (int (*)(void))dlsym(libpython, "PyGILState_Ensure");
    int (*fin)(void) = (int (*)(void))dlsym(libpython, "Py_FinalizeEx");
    if (!ensure || !fin) die("libpython lacks PyGILState_Ensure/Py_FinalizeEx");
    ensure();
    printf("python_finalize %s\n", fin() == 0 ? "ok" : "failed");
}

static void run_grid(fmi2Component c, double t, double h, double tstop)
{
    long counts[6] = {0}, n = 0;
    double last = 0.0;
    while (t < tstop) {
        double hk = t + h > tstop ? tstop - t : h;
        fmi2Status s = F.DoStep(c, t, hk, fmi2True);
        counts[(unsigned)s < 6 ? s : 5]++;
        n++;
        last = hk;
        if (s > fmi2Warning) break;
        t += hk;
    }
    printf("grid steps %ld ok %ld warning %ld discard %ld error %ld last_h %.17g\n", n, counts[0], counts[1],
           counts[2], counts[3] + counts[4] + counts[5], last);
}

static void command(int argc, char **argv)
{
    const char *cmd = argv[0];
    if (!strcmp(cmd, "python_init")) {
        python_init(argv[1]);
        return;
    }
    if (!strcmp(cmd, "python_finalize")) {
        python_finalize();
        return;
    }
    if (!strcmp(cmd, "py_thread_state")) {
        /* the process's libpython: the host's (python_init) or the one the loader loaded RTLD_GLOBAL */
        void *(*this_state)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyGILState_GetThisThreadState");
        int (*is_init)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        const char *answer = !this_state || !is_init || !is_init() ? "nopython" : this_state() ? "yes" : "no";
        printf("py_thread_state %s\n", answer);
        return;
    }
    if (!strcmp(cmd, "resource_uri")) {
        if (argc < 2) die("resource_uri URI");
        snprintf(resource_uri, sizeof resource_uri, "%s", argv[1]);
        printf("resource_uri ok\n");
        return;
    }
    if (!strcmp(cmd, "ignore_sigchld")) {
        signal(SIGCHLD, SIG_IGN);
        printf("ignore_sigchld ok\n");
        return;
    }
    if (!strcmp(cmd, "load")) {
        load(argv[1]);
        return;
    }
    if (!strcmp(cmd, "cycles")) {
        run_cycles(argc, argv);
        return;
    }
    if (!strcmp(cmd, "rss")) {
        printf("rss %ld\n", rss_kb());
        return;
    }
    if (argc < 2) die("%s: missing instance slot", cmd);
    int i = slot(argv[1]);
    fmi2Component c = inst[i];
    if (!strcmp(cmd, "instantiate")) {
        if (argc < 5) die("instantiate I NAME GUID LOGGING [me]");
        fmi2Type type = argc > 5 && !strcmp(argv[5], "me") ? fmi2ModelExchange : fmi2CoSimulation;
        inst[i] = F.Instantiate(strcmp(argv[2], "-") ? argv[2] : "", type, argv[3], resource_uri, &callbacks,
                                fmi2False, atoi(argv[4]) ? fmi2True : fmi2False);
        printf("instantiate %s\n", inst[i] ? "ok" : "null");
    } else if (!strcmp(cmd, "free")) {
        F.FreeInstance(c);
        inst[i] = NULL;
        printf("free ok\n");
    } else if (!strcmp(cmd, "setup")) {
        print_status(cmd, F.SetupExperiment(c, fmi2False, 0.0, strtod(argv[2], NULL), argc > 3 ? fmi2True : fmi2False,
                                            argc > 3 ? strtod(argv[3], NULL) : 0.0));
    } else if (!strcmp(cmd, "grid")) {
        if (argc < 5) die("grid I T0 H TSTOP");
        run_grid(c, strtod(argv[2], NULL), strtod(argv[3], NULL), strtod(argv[4], NULL));
    } else if (!strcmp(cmd, "enter")) {
        print_status(cmd, F.EnterInitializationMode(c));
    } else if (!strcmp(cmd, "exit")) {
        print_status(cmd, F.ExitInitializationMode(c));
    } else if (!strcmp(cmd, "terminate")) {
        print_status(cmd, F.Terminate(c));
    } else if (!strcmp(cmd, "reset")) {
        print_status(cmd, F.Reset(c));
    } else if (!strcmp(cmd, "step")) {
        print_status(cmd, F.DoStep(c, strtod(argv[2], NULL), strtod(argv[3], NULL), fmi2True));
    } else if (!strcmp(cmd, "set_real") || !strcmp(cmd, "set_bool") || !strcmp(cmd, "set_int")) {
        size_t n = (size_t)(argc - 2) / 2;
        fmi2ValueReference vr[MAXARG];
        fmi2Real x[MAXARG];
        fmi2Integer b[MAXARG];
        for (size_t k = 0; k < n; k++) {
            vr[k] = (fmi2ValueReference)strtoul(argv[2 + 2 * k], NULL, 10);
            x[k] = strtod(argv[3 + 2 * k], NULL);
            b[k] = atoi(argv[3 + 2 * k]);
        }
        fmi2Status s = cmd[4] == 'r' ? F.SetReal(c, vr, n, x)
                       : cmd[4] == 'b' ? F.SetBoolean(c, vr, n, b) : F.SetInteger(c, vr, n, b);
        print_status(cmd, s);
    } else if (!strcmp(cmd, "get_real") || !strcmp(cmd, "get_bool") || !strcmp(cmd, "get_int")) {
        size_t n = (size_t)(argc - 2);
        fmi2ValueReference vr[MAXARG];
        fmi2Real x[MAXARG];
        fmi2Integer b[MAXARG];
        for (size_t k = 0; k < n; k++) vr[k] = (fmi2ValueReference)strtoul(argv[2 + k], NULL, 10);
        fmi2Status s = cmd[4] == 'r' ? F.GetReal(c, vr, n, x)
                       : cmd[4] == 'b' ? F.GetBoolean(c, vr, n, b) : F.GetInteger(c, vr, n, b);
        printf("%s %s", cmd, status_name(s));
        for (size_t k = 0; k < n; k++) {
            if (cmd[4] == 'r')
                printf(" %.17g", x[k]);
            else
                printf(" %d", b[k]);
        }
        printf("\n");
    } else if (!strcmp(cmd, "debug_logging")) {
        fmi2String cats[MAXARG];
        size_t n = (size_t)(argc - 3);
        for (size_t k = 0; k < n; k++) cats[k] = argv[3 + k];
        print_status(cmd, F.SetDebugLogging(c, atoi(argv[2]) ? fmi2True : fmi2False, n, cats));
    } else if (!strcmp(cmd, "get_state")) {
        print_status(cmd, F.GetFMUstate(c, &states[slot(argv[2])]));
    } else if (!strcmp(cmd, "set_state")) {
        print_status(cmd, F.SetFMUstate(c, states[slot(argv[2])]));
    } else if (!strcmp(cmd, "free_state")) {
        print_status(cmd, F.FreeFMUstate(c, &states[slot(argv[2])]));
    } else if (!strcmp(cmd, "serialize")) {
        size_t size = 0;
        fmi2Status s = F.SerializedFMUstateSize(c, states[slot(argv[2])], &size);
        if (s <= fmi2Warning) {
            size += argc > 4 ? (size_t)atol(argv[4]) : 0;
            fmi2Byte *buf = malloc(size ? size : 1);
            memset(buf, 0x55, size ? size : 1); /* not zero: what the FMU leaves unwritten shows */
            s = F.SerializeFMUstate(c, states[slot(argv[2])], buf, size);
            FILE *f = fopen(argv[3], "wb");
            if (!f || fwrite(buf, 1, size, f) != size) die("cannot write %s", argv[3]);
            fclose(f);
            free(buf);
        }
        printf("serialize %s %zu\n", status_name(s), size);
    } else if (!strcmp(cmd, "deserialize")) {
        FILE *f = fopen(argv[3], "rb");
        if (!f) die("cannot read %s", argv[3]);
        static fmi2Byte buf[1 << 20];
        size_t size = fread(buf, 1, sizeof buf, f);
        fclose(f);
        print_status(cmd, F.DeSerializeFMUstate(c, buf, size, &states[slot(argv[2])]));
    } else if (!strcmp(cmd, "last_successful_time")) {
        fmi2Real t = 0;
        fmi2Status s = F.GetRealStatus(c, fmi2LastSuccessfulTime, &t);
        printf("%s %s %.17g\n", cmd, status_name(s), t);
    } else {
        die("unknown command %s", cmd);
    }
}

static void run_line(char *line)
{
    char *args[MAXARG + 8];
    int n = 0;
    for (char *tok = strtok(line, " \t\r\n"); tok && n < MAXARG + 8; tok = strtok(NULL, " \t\r\n"))
        args[n++] = tok;
    if (n == 0 || args[0][0] == '#') return;
    command(n, args);
}

/* the lines between thread_begin and thread_end, run by one thread the host starts (not Python) */
static struct {
    char **lines;
    int n, cap, open;
} block;

static void *run_block(void *arg)
{
    (void)arg;
    for (int i = 0; i < block.n; i++) run_line(block.lines[i]);
    return NULL;
}

static void end_block(void)
{
    pthread_t t;
    if (pthread_create(&t, NULL, run_block, NULL) != 0 || pthread_join(t, NULL) != 0) die("thread_end: pthread");
    for (int i = 0; i < block.n; i++) free(block.lines[i]);
    block.n = block.open = 0;
    printf("thread_end ok\n");
}

static int is_word(const char *line, const char *word)
{
    size_t l = strlen(word);
    return !strncmp(line, word, l) && (!line[l] || strchr(" \t\r\n", line[l]));
}

int main(int argc, char **argv)
{
    if (argc != 3) die("usage: fmi2_host FMU_DIR SCRIPT");
    fmu_dir = argv[1];
    FILE *f = strcmp(argv[2], "-") ? fopen(argv[2], "r") : stdin;
    if (!f) die("cannot open %s", argv[2]);
    setvbuf(stdout, NULL, _IOLBF, 0);
    static char line[1 << 16];
    while (fgets(line, sizeof line, f)) {
        if (is_word(line, "thread_begin")) {
            if (block.open) die("thread_begin inside thread_begin");
            block.open = 1;
        } else if (is_word(line, "thread_end")) {
            if (!block.open) die("thread_end without thread_begin");
            end_block();
        } else if (block.open) {
            if (block.n == block.cap) {
                block.cap = 2 * block.cap + 16;
                if (!(block.lines = realloc(block.lines, block.cap * sizeof *block.lines))) die("out of memory");
            }
            if (!(block.lines[block.n++] = strdup(line))) die("out of memory");
        } else {
            run_line(line);
        }
    }
    if (block.open) die("thread_begin without thread_end");
    return 0;
}
