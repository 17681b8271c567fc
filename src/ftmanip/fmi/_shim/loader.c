/*
 * loader.c -- the wrapped library, once per process (FMI-version neutral; shim.h): found beside
 * this shim, shared by build id, ended in the right order at exit; and the Python modules of FMUs
 * that are gone dropped before an instantiation.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <elf.h>
#include <link.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shim.h"

static void* lib = NULL;

/* Workaround for a pythonfmu 0.7.0 bug at process exit: its global std::shared_ptr<PyState> is
   destroyed by a C++ static destructor (run by exit()), and later the library destructor
   onLibraryUnload() -> finalizePythonInterpreter() (run by _dl_fini) assigns nullptr to the
   destroyed pointer: a use after free that corrupts the heap; the process then aborts in a later
   destructor ("corrupted double-linked list", SIGABRT, exit status 134) in about one run in four of
   1000 instantiate/free cycles. Calling finalizePythonInterpreter() first, from an exit handler
   registered right after the library was loaded (exit handlers run last in, first out, so before
   the library's static destructors), empties the pointer: both later steps become no-ops. Python
   always runs before pythonfmu starts (a Python host, or python_runtime.c), so the PyState
   destructor only joins its (finished) thread; then the interpreter this shim started, if any,
   ends (ftm_stop_python). */
static void finalize_at_exit(void)
{
    void (*fin)(void) = lib ? (void (*)(void))dlsym(lib, "finalizePythonInterpreter") : NULL;
    if (fin) fin();
    ftm_stop_python();
}

/* Several of our FMUs one after the other in one process: each FMU's Python modules (its slave
   module, ftmanip) stay in sys.modules after the host deletes its unpacked folder (fmpy's
   simulate_fmu does), and pythonfmu then re-reads the slave module from a file that is gone.  Before
   an instantiation in a process whose Python already runs, drop the entries of those modules whose
   files no longer exist, so this FMU imports its own copies; also the resources folders that
   pythonfmu put on sys.path and that are gone, and the import finders of folders that are gone
   (each keeps its folder's listing): nothing is left of a gone FMU.  pythonfmu's modules stay:
   they import nothing later, and a copy per load would stay pinned in typing's caches (its enums
   in Optional[...] annotations) for the next 128 loads.  The dropped modules (reference cycles)
   are collected right away: left to the collector's schedule, a few FMUs' worth accumulated first
   and raised the heap's high-water mark by about 12 MiB.  Live instances keep the module objects
   they hold.  One expression, so nothing is left in __main__. */
static const char* purge_stale_modules =
    "(lambda sys, os, gc, stale: ("
    " [sys.modules.pop(n, None) and None for n in stale],"
    " [sys.path.remove(p) for p in list(sys.path)"
    "  if isinstance(p, str) and os.path.basename(p) == 'resources' and not os.path.isdir(p)],"
    " [sys.path_importer_cache.pop(p, None) for p in list(sys.path_importer_cache)"
    "  if isinstance(p, str) and not os.path.exists(p)],"
    " stale and gc.collect()))"
    "(__import__('sys'), __import__('os'), __import__('gc'),"
    " [n for n, m in list(__import__('sys').modules.items())"
    "  if (n.split('.')[0] == 'ftmanip' or n.endswith('_ftimpl') or n == MODEL)"
    "  and getattr(m, '__file__', None) and not __import__('os').path.exists(m.__file__)])";

void ftm_forget_stale_modules(void)
{
    int (*initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    int (*run)(const char*) = (int (*)(const char*))dlsym(RTLD_DEFAULT, "PyRun_SimpleString");
    int (*ensure)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    void (*release)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "PyGILState_Release");
    Dl_info info;
    if (!initialized || !run || !ensure || !release || !initialized() || !dladdr((void*)&ftm_forget_stale_modules, &info)
        || !info.dli_fname)
        return;
    const char* base = strrchr(info.dli_fname, '/');
    char model[256], code[2048];
    snprintf(model, sizeof model, "%s", base ? base + 1 : info.dli_fname);
    char* dot = strrchr(model, '.');
    if (dot) *dot = 0;
    for (char* c = model; *c; c++)
        if (!(*c == '_' || (*c >= '0' && *c <= '9') || (*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z'))) return;
    const char* at = strstr(purge_stale_modules, "MODEL");
    snprintf(code, sizeof code, "%.*s'%s'%s", (int)(at - purge_stale_modules), purge_stale_modules, model, at + 5);
    int g = ensure();
    run(code);
    release(g);
}

/* One pythonfmu library per process, whatever the number of our FMUs loaded and unloaded.  glibc
   never unmaps pythonfmu-export.so once loaded: it defines STB_GNU_UNIQUE symbols (C++ inline
   statics), which make it NODELETE, and libstdc++ binds to its copies of libstdc++ templates.  So
   every load of a freshly unpacked FMU (fmpy's simulate_fmu unpacks each run into a new folder)
   used to leave a copy mapped, about 300 KiB each.  A loaded copy of the very same binary (the
   same GNU build id) is reused instead; the first loader owns it, keeps itself mapped for the exit
   handler (one copy of this shim) and is the only one to register that handler. */
static int build_id(const unsigned char* notes, size_t len, const unsigned char** id)
{
    size_t k = 0;
    while (k + 12 <= len) {
        unsigned namesz, descsz, type;
        memcpy(&namesz, notes + k, 4); memcpy(&descsz, notes + k + 4, 4); memcpy(&type, notes + k + 8, 4);
        size_t name = k + 12, desc = name + ((namesz + 3u) & ~3u), next = desc + ((descsz + 3u) & ~3u);
        if (next > len) break;
        if (type == NT_GNU_BUILD_ID && namesz == 4 && memcmp(notes + name, "GNU", 4) == 0 && descsz > 0
            && descsz <= 64) {
            *id = notes + desc;
            return (int)descsz;
        }
        k = next;
    }
    return 0;
}

/* The GNU build id of the ELF file at path (0 if none or unreadable). */
static int file_build_id(const char* path, unsigned char out[64])
{
    unsigned char head[8192];
    FILE* f = fopen(path, "rb");
    if (!f) return 0;
    size_t got = fread(head, 1, sizeof head, f);
    fclose(f);
    const ElfW(Ehdr)* eh = (const ElfW(Ehdr)*)head;
    if (got < sizeof *eh || memcmp(eh->e_ident, ELFMAG, SELFMAG) != 0 || eh->e_phentsize != sizeof(ElfW(Phdr)))
        return 0;
    for (int i = 0; i < eh->e_phnum; i++) {
        size_t at = eh->e_phoff + (size_t)i * sizeof(ElfW(Phdr));
        if (at + sizeof(ElfW(Phdr)) > got) return 0;
        const ElfW(Phdr)* ph = (const ElfW(Phdr)*)(head + at);
        const unsigned char* id;
        int n;
        if (ph->p_type == PT_NOTE && ph->p_offset + ph->p_filesz <= got
            && (n = build_id(head + ph->p_offset, ph->p_filesz, &id)) > 0) {
            memcpy(out, id, (size_t)n);
            return n;
        }
    }
    return 0;
}

struct loaded_copy { const unsigned char* id; int n; const char* file; char name[4096]; };

static int find_loaded_copy(struct dl_phdr_info* info, size_t size, void* data)
{
    (void)size;
    struct loaded_copy* want = (struct loaded_copy*)data;
    const char* base = info->dlpi_name ? strrchr(info->dlpi_name, '/') : NULL;
    if (!base || strcmp(base + 1, want->file) != 0) return 0;
    for (int i = 0; i < info->dlpi_phnum; i++) {
        const ElfW(Phdr)* ph = &info->dlpi_phdr[i];
        const unsigned char* id;
        if (ph->p_type == PT_NOTE
            && build_id((const unsigned char*)(info->dlpi_addr + ph->p_vaddr), ph->p_memsz, &id) == want->n
            && memcmp(id, want->id, (size_t)want->n) == 0) {
            snprintf(want->name, sizeof want->name, "%s", info->dlpi_name);
            return 1;
        }
    }
    return 0;
}

void* ftm_wrapped_library(const char* file)
{
    if (!lib) {
        if (!ftm_ensure_python()) return NULL;
        Dl_info info;
        char path[4096];
        if (!dladdr((void*)&ftm_wrapped_library, &info) || !info.dli_fname) return NULL;
        strncpy(path, info.dli_fname, sizeof(path) - 64);
        path[sizeof(path) - 64] = 0;
        char* slash = strrchr(path, '/');
        if (slash) slash[1] = 0; else path[0] = 0;
        strncat(path, file, sizeof(path) - strlen(path) - 1);
        unsigned char id[64];
        struct loaded_copy copy = {id, file_build_id(path, id), file, ""};
        if (copy.n > 0 && dl_iterate_phdr(find_loaded_copy, &copy))
            lib = dlopen(copy.name, RTLD_NOW | RTLD_NOLOAD);  /* by its name: its file may be gone */
        if (!lib) {
            lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
            if (!lib) return NULL;
            /* the owner stays mapped until exit (the importer may dlclose it): the handler stays valid */
            dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
            atexit(finalize_at_exit);
        }
    }
    return lib;
}
