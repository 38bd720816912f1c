/* Corpus replay without libFuzzer: links with one harness (fuzz_T.c) and calls its
 * LLVMFuzzerTestOneInput on every file of the directories given, in name order, each in a
 * buffer of exactly its size (so a sanitizer sees any read past the end). With no arguments,
 * a program named replay_T replays tests/fuzz/corpus/T/ and tests/fuzz/crashes/T/ (from the
 * repository root: tests/run.sh runs it there). A crash, leak or abort ends the program, which
 * tests/run.sh reports; otherwise it prints "N passed, 0 failed" (N: the files replayed), or
 * "N passed, 1 failed" when a directory cannot be read or holds no file at all. */
#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "fuzz.h"

/* The input being replayed, named on stderr when it kills the program (by a signal, or by a
 * sanitizer report: the sanitizers' death callback, present only in a sanitized build). */
static char g_current[4096];

static void say_current(void)
{
    static const char pre[] = "replay: the failing input is ";
    if (write(2, pre, sizeof pre - 1) < 0 || write(2, g_current, strlen(g_current)) < 0 ||
        write(2, "\n", 1) < 0)
        return;
}

static void on_signal(int sig)
{
    say_current();
    signal(sig, SIG_DFL);
    raise(sig);
}

#if defined(__GNUC__)
void __sanitizer_set_death_callback(void (*cb)(void)) __attribute__((weak));
#endif

static int cmp_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Reads path whole into a new buffer of exactly its size (1 byte for an empty file). */
static unsigned char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    unsigned char *b = NULL;
    size_t n = 0, cap = 0;
    for (;;) {
        if (n == cap) {
            size_t nc = cap ? 2 * cap : 4096;
            unsigned char *nb = realloc(b, nc);
            if (!nb) break;
            b = nb;
            cap = nc;
        }
        size_t got = fread(b + n, 1, cap - n, f);
        n += got;
        if (got == 0) break;
    }
    int bad = ferror(f) || (n == cap && !feof(f));
    fclose(f);
    unsigned char *exact = bad ? NULL : malloc(n ? n : 1);
    if (exact) memcpy(exact, b, n);
    free(b);
    *size = n;
    return exact;
}

/* Replays every regular file of dir; returns the count, or -1 if dir cannot be read. */
static long replay_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return -1;
    char **names = NULL;
    size_t nn = 0, cap = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.') continue;
        if (nn == cap) {
            cap = cap ? 2 * cap : 64;
            char **nb = realloc(names, cap * sizeof *names);
            if (!nb) abort();
            names = nb;
        }
        names[nn] = strdup(e->d_name);
        if (!names[nn]) abort();
        nn++;
    }
    closedir(d);
    if (nn) qsort(names, nn, sizeof *names, cmp_names);
    long count = 0;
    for (size_t i = 0; i < nn; i++) {
        char *path = g_current;
        snprintf(path, sizeof g_current, "%s/%s", dir, names[i]);
        size_t size = 0;
        unsigned char *data = read_all(path, &size);
        if (data) {
            LLVMFuzzerTestOneInput(data, size);
            free(data);
            count++;
        }
        free(names[i]);
    }
    free(names);
    return count;
}

int main(int argc, char **argv)
{
    char corpus[512], crashes[512];
    char *defaults[2] = { corpus, crashes };
    char **dirs = argv + 1;
    int ndirs = argc - 1;
    if (ndirs == 0) {
        const char *name = strrchr(argv[0], '/');
        name = name ? name + 1 : argv[0];
        if (strncmp(name, "replay_", 7) != 0) {
            fprintf(stderr, "usage: replay_TARGET [DIR...]\n");
            return 2;
        }
        snprintf(corpus, sizeof corpus, "tests/fuzz/corpus/%s", name + 7);
        snprintf(crashes, sizeof crashes, "tests/fuzz/crashes/%s", name + 7);
        dirs = defaults;
        ndirs = 2;
    }
    int sanitized = 0;
#if defined(__GNUC__)
    if (__sanitizer_set_death_callback) {
        __sanitizer_set_death_callback(say_current);
        sanitized = 1;
    }
#endif
    signal(SIGABRT, on_signal);
    if (!sanitized) { /* a sanitizer has its own handlers for these, and a better report */
        signal(SIGSEGV, on_signal);
        signal(SIGBUS, on_signal);
        signal(SIGFPE, on_signal);
    }
    long passed = 0;
    int failed = 0;
    for (int i = 0; i < ndirs; i++) {
        long n = replay_dir(dirs[i]);
        if (n < 0) {
            fprintf(stderr, "cannot read directory %s\n", dirs[i]);
            failed++;
        } else {
            passed += n;
        }
    }
    if (passed == 0 && !failed) {
        fprintf(stderr, "no input files found\n");
        failed = 1;
    }
    printf("%ld passed, %d failed\n", passed, failed);
    return failed != 0;
}
