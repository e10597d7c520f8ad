/* fmi3_host: a small FMI 3.0 co-simulation importer in C, for tests/test_fmi3.py.
 *
 *     fmi3_host FMU_DIR ID < SCRIPT
 *
 * FMU_DIR is an extracted FMU; the host dlopens FMU_DIR/binaries/x86_64-linux/ID.so and runs
 * the script read from standard input, one command per line, on one instance; every command
 * prints one line on standard output, "<command> <STATUS> [values]":
 *
 *     instantiate NAME TOKEN LOG      -> instantiate ok|null   (LOG 0/1: loggingOn)
 *     enter T0                        fmi3EnterInitializationMode(no tolerance, T0, no stop time)
 *     exit | terminate | reset | free
 *     set_f64 VR X [X ...]            one variable, its values (strtod: nan, inf accepted)
 *     get_f64 VR N                    -> get_f64 STATUS x1 .. xN   (%.17g)
 *     set_bool VR B | get_bool VR     (one scalar)
 *     step T H                        -> step STATUS lastSuccessfulTime
 *     get_state S | set_state S | free_state S      (S: state slot 0..7)
 *     reserialize S D                 serialize state S, deserialize it into slot D
 *     serialize S FILE | deserialize S FILE         (the serialized state in a file)
 *     cycles N WARMUP TOKEN           N x (instantiate, enter, exit, 10 steps, free) ->
 *                                     cycles N worst STATUS rss_kb_after_warmup A rss_kb_end B
 *
 * Log messages go to standard error as "[STATUS] category: message".  Compiled against the
 * official FMI 3.0 headers (fmpy ships them).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static const char *status_name(int s)
{
    static const char *names[] = {"OK", "Warning", "Discard", "Error", "Fatal"};
    return (unsigned)s < 5 ? names[s] : "Invalid";
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    fprintf(stderr, "[%s] %s: %s\n", status_name(status), category ? category : "", message ? message : "");
    fflush(stderr);
}

#define API(X)                                                                                              \
    X(InstantiateCoSimulation) X(FreeInstance) X(EnterInitializationMode) X(ExitInitializationMode)          \
    X(Terminate) X(Reset) X(SetFloat64) X(GetFloat64) X(SetBoolean) X(GetBoolean) X(DoStep) X(GetFMUState)   \
    X(SetFMUState) X(FreeFMUState) X(SerializedFMUStateSize) X(SerializeFMUState) X(DeserializeFMUState)     \
    X(GetVersion)
static struct {
#define FIELD(name) fmi3##name##TYPE *name;
    API(FIELD)
#undef FIELD
} F;

static fmi3Instance inst;
static fmi3FMUState states[8];
static char resources[8192];

static long rss_kb(void)
{
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f) {
        if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
        fclose(f);
    }
    return resident * 4;
}

static fmi3Instance instantiate(const char *name, const char *token, int log)
{
    return F.InstantiateCoSimulation(name, token, resources, fmi3False, log ? fmi3True : fmi3False, fmi3False,
                                     fmi3False, NULL, 0, NULL, logger, NULL);
}

static int step(double t, double h, double *last)
{
    fmi3Boolean event, terminate, early;
    return F.DoStep(inst, t, h, fmi3True, &event, &terminate, &early, last);
}

/* The serialized bytes of state slot S (malloc'ed, *size long), NULL after a status > Warning in *st */
static fmi3Byte *serialize(int slot, size_t *size, int *st)
{
    *size = 0;
    *st = F.SerializedFMUStateSize(inst, states[slot & 7], size);
    fmi3Byte *buf = malloc(*size ? *size : 1);
    if (*st <= fmi3Warning) *st = F.SerializeFMUState(inst, states[slot & 7], buf, *size);
    if (*st > fmi3Warning) {
        free(buf);
        return NULL;
    }
    return buf;
}

static void cycles(int n, int warm, const char *token)
{
    int worst = fmi3OK;
    long rss_warm = rss_kb();
    for (int i = 0; i < n; i++) {
        if (i == warm) rss_warm = rss_kb();
        inst = instantiate("cycle", token, 0);
        if (!inst) {
            worst = fmi3Fatal;
            break;
        }
        int st[3] = {F.EnterInitializationMode(inst, fmi3False, 0.0, 0.0, fmi3False, 0.0), F.ExitInitializationMode(inst), 0};
        double last;
        for (int k = 0; k < 10; k++) {
            int s = step(k * 1e-3, 1e-3, &last);
            if (s > st[2]) st[2] = s;
        }
        for (int j = 0; j < 3; j++)
            if (st[j] > worst) worst = st[j];
        F.FreeInstance(inst);
    }
    inst = NULL;
    printf("cycles %d worst %s rss_kb_after_warmup %ld rss_kb_end %ld\n", n, status_name(worst), rss_warm, rss_kb());
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: fmi3_host FMU_DIR ID < SCRIPT\n");
        return 2;
    }
    char path[8192];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", argv[1], argv[2]);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "fmi3_host: dlopen %s: %s\n", path, dlerror());
        return 2;
    }
#define LOAD(name)                                                                                          \
    if (!(*(void **)(&F.name) = dlsym(h, "fmi3" #name))) {                                                    \
        fprintf(stderr, "fmi3_host: %s has no fmi3" #name "\n", path);                                        \
        return 2;                                                                                           \
    }
    API(LOAD)
#undef LOAD
    if (strcmp(F.GetVersion(), fmi3Version) != 0) {
        fprintf(stderr, "fmi3_host: fmi3GetVersion() = %s\n", F.GetVersion());
        return 2;
    }
    if (!realpath(argv[1], resources)) return 2;
    strncat(resources, "/resources/", sizeof resources - strlen(resources) - 1); /* a path, with the separator */

    char line[65536];
    while (fgets(line, sizeof line, stdin)) {
        char *w[1024];
        int n = 0;
        for (char *tok = strtok(line, " \t\r\n"); tok && n < 1024; tok = strtok(NULL, " \t\r\n")) w[n++] = tok;
        if (n == 0) continue;
        const char *cmd = w[0];
        int st = fmi3OK;
        if (!strcmp(cmd, "instantiate") && n == 4) {
            inst = instantiate(w[1], w[2], atoi(w[3]));
            printf("instantiate %s\n", inst ? "ok" : "null");
        } else if (!strcmp(cmd, "enter") && n == 2) {
            printf("enter %s\n", status_name(F.EnterInitializationMode(inst, fmi3False, 0.0, strtod(w[1], NULL), fmi3False, 0.0)));
        } else if (!strcmp(cmd, "exit")) {
            printf("exit %s\n", status_name(F.ExitInitializationMode(inst)));
        } else if (!strcmp(cmd, "terminate")) {
            printf("terminate %s\n", status_name(F.Terminate(inst)));
        } else if (!strcmp(cmd, "reset")) {
            printf("reset %s\n", status_name(F.Reset(inst)));
        } else if (!strcmp(cmd, "free")) {
            F.FreeInstance(inst);
            inst = NULL;
            printf("free ok\n");
        } else if (!strcmp(cmd, "set_f64") && n >= 3) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(w[1], NULL, 10);
            double x[1024];
            for (int i = 2; i < n; i++) x[i - 2] = strtod(w[i], NULL);
            printf("set_f64 %s\n", status_name(F.SetFloat64(inst, &vr, 1, x, (size_t)(n - 2))));
        } else if (!strcmp(cmd, "get_f64") && n == 3) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(w[1], NULL, 10);
            size_t k = strtoul(w[2], NULL, 10);
            double x[1024] = {0};
            st = F.GetFloat64(inst, &vr, 1, x, k);
            printf("get_f64 %s", status_name(st));
            for (size_t i = 0; i < k && i < 1024; i++) printf(" %.17g", x[i]);
            printf("\n");
        } else if (!strcmp(cmd, "set_bool") && n == 3) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(w[1], NULL, 10);
            fmi3Boolean b = atoi(w[2]) != 0;
            printf("set_bool %s\n", status_name(F.SetBoolean(inst, &vr, 1, &b, 1)));
        } else if (!strcmp(cmd, "get_bool") && n == 2) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(w[1], NULL, 10);
            fmi3Boolean b = fmi3False;
            st = F.GetBoolean(inst, &vr, 1, &b, 1);
            printf("get_bool %s %d\n", status_name(st), b ? 1 : 0);
        } else if (!strcmp(cmd, "step") && n == 3) {
            double last = -1.0;
            st = step(strtod(w[1], NULL), strtod(w[2], NULL), &last);
            printf("step %s %.17g\n", status_name(st), last);
        } else if (!strcmp(cmd, "get_state") && n == 2) {
            printf("get_state %s\n", status_name(F.GetFMUState(inst, &states[atoi(w[1]) & 7])));
        } else if (!strcmp(cmd, "set_state") && n == 2) {
            printf("set_state %s\n", status_name(F.SetFMUState(inst, states[atoi(w[1]) & 7])));
        } else if (!strcmp(cmd, "free_state") && n == 2) {
            printf("free_state %s\n", status_name(F.FreeFMUState(inst, &states[atoi(w[1]) & 7])));
        } else if (!strcmp(cmd, "reserialize") && n == 3) {
            size_t size;
            fmi3Byte *buf = serialize(atoi(w[1]), &size, &st);
            if (buf) st = F.DeserializeFMUState(inst, buf, size, &states[atoi(w[2]) & 7]);
            free(buf);
            printf("reserialize %s %zu\n", status_name(st), size);
        } else if (!strcmp(cmd, "serialize") && n == 3) {
            size_t size;
            fmi3Byte *buf = serialize(atoi(w[1]), &size, &st);
            FILE *f = buf ? fopen(w[2], "wb") : NULL;
            if (buf && (!f || fwrite(buf, 1, size, f) != size)) st = fmi3Fatal;
            if (f) fclose(f);
            free(buf);
            printf("serialize %s %zu\n", status_name(st), size);
        } else if (!strcmp(cmd, "deserialize") && n == 3) {
            static fmi3Byte buf[1 << 20];
            FILE *f = fopen(w[2], "rb");
            size_t size = f ? fread(buf, 1, sizeof buf, f) : 0;
            if (f) fclose(f);
            st = F.DeserializeFMUState(inst, buf, size, &states[atoi(w[1]) & 7]);
            printf("deserialize %s %zu\n", status_name(st), size);
        } else if (!strcmp(cmd, "cycles") && n == 4) {
            cycles(atoi(w[1]), atoi(w[2]), w[3]);
        } else {
            fprintf(stderr, "fmi3_host: bad command: %s (%d words)\n", cmd, n);
            return 2;
        }
        fflush(stdout);
    }
    return 0;
}
