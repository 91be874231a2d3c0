/* Makes any use of a deleted C++ object crash at once, loaded with LD_PRELOAD.
 *
 * Every block that operator new returns to code of a library whose path contains $WATCH_LIBRARY gets
 * pages of its own; its delete (by whatever code) makes those pages inaccessible and never reuses
 * them. A later read or write of the object then ends the process with SIGSEGV, whatever the heap's
 * layout -- unlike the heap corruption the same access causes without it, which crashes only now
 * and then. The other blocks are ordinary malloc blocks.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#define MAX_GUARDED 65536

static struct {
    void* block;
    size_t length;
} guarded[MAX_GUARDED];
static size_t guarded_count;

static int from_watched_library(void* caller)
{
    const char* library = getenv("WATCH_LIBRARY");
    Dl_info info;
    return library != NULL && dladdr(caller, &info) != 0 && info.dli_fname != NULL
        && strstr(info.dli_fname, library) != NULL;
}

static void* allocate(size_t size, void* caller)
{
    if (guarded_count < MAX_GUARDED && from_watched_library(caller)) {
        size_t page = (size_t)sysconf(_SC_PAGESIZE);
        size_t length = (size + page - 1) / page * page;
        void* block = mmap(NULL, length == 0 ? page : length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (block == MAP_FAILED) abort();
        guarded[guarded_count].block = block;
        guarded[guarded_count].length = length == 0 ? page : length;
        guarded_count++;
        return block;
    }
    void* block = malloc(size == 0 ? 1 : size);
    if (block == NULL) abort(); /* where operator new would throw std::bad_alloc */
    return block;
}

static void release(void* block)
{
    if (block == NULL) return;
    for (size_t k = guarded_count; k-- > 0;) {
        if (guarded[k].block == block) {
            mprotect(block, guarded[k].length, PROT_NONE);
            return;
        }
    }
    free(block);
}

/* operator new(std::size_t), operator delete(void*), operator delete(void*, std::size_t) */
void* _Znwm(size_t size) { return allocate(size, __builtin_return_address(0)); }
void _ZdlPv(void* block) { release(block); }
void _ZdlPvm(void* block, size_t size) { (void)size; release(block); }
