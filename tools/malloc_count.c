/* LD_PRELOAD shim counting malloc/calloc/realloc calls (glibc). Used by
   tools/kernel_mallocs.py to show that the kernel's step loop does not allocate. */
#include <stddef.h>
extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
static volatile long counter = 0;
long pinospine_malloc_count(void) { return counter; }
void *malloc(size_t n) { ++counter; return __libc_malloc(n); }
void *calloc(size_t a, size_t n) { ++counter; return __libc_calloc(a, n); }
void *realloc(void *p, size_t n) { ++counter; return __libc_realloc(p, n); }
