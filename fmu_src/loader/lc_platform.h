/* The few operating-system services the loader needs, for Linux (glibc 2.17 or newer), macOS
 * and Windows.  Linux is the platform the project builds, ships and tests; the macOS and
 * Windows paths are compile-checked only (tests/test_loader_portable.py, with zig cc): they
 * let someone on those systems build the binary from the FMU's sources/, but nobody has run it.
 *
 * Part of lc_loader.c (included once: the FMU's sources/ list one translation unit). */
#ifndef LC_PLATFORM_H
#define LC_PLATFORM_H

#if !defined(_WIN32) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* dladdr */
#endif
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#include <io.h>
#define LC_EXPORT __declspec(dllexport)
#define LC_LIB_EXT ".dll"
#define LC_PATH_SEP ';'
#ifndef PATH_MAX
#define PATH_MAX 4096
#endif
typedef SRWLOCK lc_mutex;
#define LC_MUTEX_INIT SRWLOCK_INIT
static void lc_lock(lc_mutex *m) { AcquireSRWLockExclusive(m); }
static void lc_unlock(lc_mutex *m) { ReleaseSRWLockExclusive(m); }
typedef HMODULE lc_lib;
static lc_lib lc_dlopen(const char *path) { return LoadLibraryA(path); }
static void *lc_dlsym(lc_lib h, const char *name) { return h ? (void *)GetProcAddress(h, name) : NULL; }
static const char *lc_dlerror(void)
{
    static char text[64];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}
/* A symbol of an interpreter already in the process: python3.dll, else python3X.dll (X = 9..13). */
static void *lc_process_sym(const char *name)
{
    char dll[32];
    HMODULE h = GetModuleHandleA("python3.dll");
    for (int x = 13; !h && x >= 9; x--) {
        snprintf(dll, sizeof dll, "python3%d.dll", x);
        h = GetModuleHandleA(dll);
    }
    return lc_dlsym(h, name);
}
static int lc_self_path(const void *addr, char *out, size_t n)
{
    HMODULE h = NULL;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)addr, &h))
        return -1;
    DWORD k = GetModuleFileNameA(h, out, (DWORD)n);
    return k == 0 || k >= n ? -1 : 0;
}
static int lc_realpath(const char *p, char *out) { return _fullpath(out, p, PATH_MAX) ? 0 : -1; }
static int lc_is_dir(const char *p)
{
    DWORD a = GetFileAttributesA(p);
    return a != INVALID_FILE_ATTRIBUTES && (a & FILE_ATTRIBUTE_DIRECTORY);
}
static int lc_is_file(const char *p)
{
    DWORD a = GetFileAttributesA(p);
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}
static const char *lc_home_dir(void) { return getenv("USERPROFILE"); }
static const char *lc_root_home(void) { return NULL; }
#define lc_popen _popen
#define lc_pclose _pclose

#else /* POSIX: Linux, macOS */
#include <dirent.h>
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <pwd.h>
#include <unistd.h>

#if defined(__linux__) && defined(__x86_64__) && defined(__GLIBC__) && !defined(LC_NO_SYMVER)
/* Bind to the glibc 2.2.5 versions: linked on glibc >= 2.34 these would need GLIBC_2.34 (the
 * functions moved from libdl into libc), so the binary would not load on RHEL 8, Ubuntu 20.04
 * or Debian 11.  The old versions stay exported by every newer glibc. */
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver dlclose,dlclose@GLIBC_2.2.5");
#endif

#define LC_EXPORT __attribute__((visibility("default")))
#ifdef __APPLE__
#define LC_LIB_EXT ".dylib"
#else
#define LC_LIB_EXT ".so.1.0"
#endif
#define LC_PATH_SEP ':'
typedef pthread_mutex_t lc_mutex;
#define LC_MUTEX_INIT PTHREAD_MUTEX_INITIALIZER
static void lc_lock(lc_mutex *m) { pthread_mutex_lock(m); }
static void lc_unlock(lc_mutex *m) { pthread_mutex_unlock(m); }
typedef void *lc_lib;
static lc_lib lc_dlopen(const char *path) { return dlopen(path, RTLD_NOW | RTLD_GLOBAL); }
static void *lc_dlsym(lc_lib h, const char *name) { return h ? dlsym(h, name) : NULL; }
static const char *lc_dlerror(void)
{
    const char *e = dlerror();
    return e ? e : "(no message)";
}
static void *lc_process_sym(const char *name) { return dlsym(RTLD_DEFAULT, name); }
static int lc_self_path(const void *addr, char *out, size_t n)
{
    Dl_info info;
    if (!dladdr(addr, &info) || !info.dli_fname) return -1;
    return snprintf(out, n, "%s", info.dli_fname) >= (int)n ? -1 : 0;
}
static int lc_realpath(const char *p, char *out) { return realpath(p, out) ? 0 : -1; }
/* without stat(): glibc >= 2.33 binds it to stat@GLIBC_2.33 */
static int lc_is_dir(const char *p)
{
    DIR *d = opendir(p);
    if (!d) return 0;
    closedir(d);
    return 1;
}
static int lc_is_file(const char *p)
{
    int fd = open(p, O_RDONLY);
    if (fd < 0) return 0;
    close(fd);
    return !lc_is_dir(p);
}
static const char *lc_home_dir(void)
{
    const char *h = getenv("HOME");
    if (h && *h) return h;
    static char home[PATH_MAX];
    struct passwd *pw = getpwuid(getuid()); /* a host started with env -i has no HOME */
    if (!pw || !pw->pw_dir) return NULL;
    snprintf(home, sizeof home, "%s", pw->pw_dir);
    return home;
}
static const char *lc_root_home(void)
{
    static char home[PATH_MAX];
    struct passwd *pw = getpwuid(0);
    if (!pw || !pw->pw_dir) return NULL;
    snprintf(home, sizeof home, "%s", pw->pw_dir); /* getpwuid's buffer is overwritten by the next call */
    return home;
}
#define lc_popen popen
#define lc_pclose pclose
#endif

/* The entries of folder `dir` (names, sorted, "." and ".." left out) into out[0..max), each of
 * at most 255 characters; returns their number (0 if the folder cannot be read). */
static int lc_cmp_names(const void *a, const void *b) { return strcmp((const char *)a, (const char *)b); }
static int lc_list_dir(const char *dir, char (*out)[256], int max)
{
    int n = 0;
#ifdef _WIN32
    char pattern[PATH_MAX];
    WIN32_FIND_DATAA fd;
    snprintf(pattern, sizeof pattern, "%s\\*", dir);
    HANDLE h = FindFirstFileA(pattern, &fd);
    if (h == INVALID_HANDLE_VALUE) return 0;
    do {
        if (strcmp(fd.cFileName, ".") && strcmp(fd.cFileName, "..") && n < max)
            snprintf(out[n++], 256, "%s", fd.cFileName);
    } while (FindNextFileA(h, &fd));
    FindClose(h);
#else
    DIR *d = opendir(dir);
    if (!d) return 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..") && n < max) snprintf(out[n++], 256, "%s", e->d_name);
    closedir(d);
#endif
    qsort(out, (size_t)n, sizeof out[0], lc_cmp_names);
    return n;
}

#endif
