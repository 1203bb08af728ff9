/* glibc compatibility of the self-contained module (issue 19; cmake/glibc_compat.cmake).
 *
 * Built on Debian 12 (glibc 2.36), the module and the static libraries it links (OpenImageIO, OpenEXR, oneTBB,
 * libstdc++) bind to symbols that glibc versioned anew after 2.17. cmake/glibc_compat.cmake links with
 * -Wl,--wrap=NAME for each of them, so every reference to NAME lands on __wrap_NAME, defined here or as a jump
 * (glibc_compat_jumps.S, generated) to the old version of the same function.
 * The ones here have no old version with the same signature:
 *   stat, fstat, lstat, fstatat (+64)   2.33: before, glibc had only __xstat & co. (the _STAT_VER 1 ABI)
 *   arc4random, getentropy              2.36, 2.25: std::random_device; the getrandom system call instead
 *   pthread_mutex_clocklock             2.30 (2.34): std::timed_mutex; pthread_mutex_timedlock on CLOCK_REALTIME
 *   __libc_single_threaded              2.32: a flag libstdc++ reads to skip atomics; 0 = "maybe threaded"
 */
#define _GNU_SOURCE
#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <time.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#define HIDDEN __attribute__((visibility("hidden")))
#define STAT_VER 1 /* _STAT_VER_LINUX on x86-64 */

int __xstat(int, const char*, struct stat*);
int __fxstat(int, int, struct stat*);
int __lxstat(int, const char*, struct stat*);
int __fxstatat(int, int, const char*, struct stat*, int);
__asm__(".symver __xstat,__xstat@GLIBC_2.2.5");
__asm__(".symver __fxstat,__fxstat@GLIBC_2.2.5");
__asm__(".symver __lxstat,__lxstat@GLIBC_2.2.5");
__asm__(".symver __fxstatat,__fxstatat@GLIBC_2.4");

HIDDEN int __wrap_stat(const char* path, struct stat* buf) { return __xstat(STAT_VER, path, buf); }
HIDDEN int __wrap_stat64(const char* path, struct stat* buf) { return __xstat(STAT_VER, path, buf); }
HIDDEN int __wrap_fstat(int fd, struct stat* buf) { return __fxstat(STAT_VER, fd, buf); }
HIDDEN int __wrap_fstat64(int fd, struct stat* buf) { return __fxstat(STAT_VER, fd, buf); }
HIDDEN int __wrap_lstat(const char* path, struct stat* buf) { return __lxstat(STAT_VER, path, buf); }
HIDDEN int __wrap_lstat64(const char* path, struct stat* buf) { return __lxstat(STAT_VER, path, buf); }
HIDDEN int __wrap_fstatat(int dirfd, const char* path, struct stat* buf, int flags) {
    return __fxstatat(STAT_VER, dirfd, path, buf, flags);
}
HIDDEN int __wrap_fstatat64(int dirfd, const char* path, struct stat* buf, int flags) {
    return __fxstatat(STAT_VER, dirfd, path, buf, flags);
}

/* Fills buf with len random bytes from the getrandom system call; returns the number of bytes it got. */
static size_t random_bytes(void* buf, size_t len) {
    char* p = (char*)buf;
    size_t got = 0;
    while (got < len) {
        long n = syscall(SYS_getrandom, p + got, len - got, 0);
        if (n > 0) got += (size_t)n;
        else if (errno != EINTR) break; /* no getrandom (Linux < 3.17) */
    }
    return got;
}

HIDDEN uint32_t __wrap_arc4random(void) {
    uint32_t v = 0;
    random_bytes(&v, sizeof v); /* on failure v stays partly 0: still a number */
    return v;
}

HIDDEN int __wrap_getentropy(void* buf, size_t len) {
    if (len > 256) {
        errno = EIO;
        return -1;
    }
    if (random_bytes(buf, len) != len) {
        errno = ENOSYS;
        return -1;
    }
    return 0;
}

/* The wait until `abstime` on `clock`, as an absolute CLOCK_REALTIME time (what pthread_mutex_timedlock takes). */
HIDDEN int __wrap_pthread_mutex_clocklock(pthread_mutex_t* m, clockid_t clock, const struct timespec* abstime) {
    if (clock == CLOCK_REALTIME) return pthread_mutex_timedlock(m, abstime);
    struct timespec now_c, now_r, real;
    clock_gettime(clock, &now_c);
    clock_gettime(CLOCK_REALTIME, &now_r);
    long long ns = (long long)(abstime->tv_sec - now_c.tv_sec) * 1000000000LL + (abstime->tv_nsec - now_c.tv_nsec) +
                   now_r.tv_nsec;
    real.tv_sec = now_r.tv_sec + (time_t)(ns / 1000000000LL);
    real.tv_nsec = (long)(ns % 1000000000LL);
    if (real.tv_nsec < 0) {
        real.tv_nsec += 1000000000L;
        real.tv_sec -= 1;
    }
    return pthread_mutex_timedlock(m, &real);
}

HIDDEN char __wrap___libc_single_threaded = 0;
