/* Finding and opening an FMU's resources; see resources.h. */
#if !defined(_WIN32) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* dladdr */
#endif
#include "resources.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#include <limits.h>
#endif

static int hex(int c) { return isdigit(c) ? c - '0' : tolower(c) - 'a' + 10; }

char *resources_from_uri(const char *uri)
{
    if (!uri || strncmp(uri, "file:", 5) != 0)
        return NULL;
    const char *p = uri + 5;
    if (strncmp(p, "///", 3) == 0)
        p += 2; /* file:///path */
    else if (strncmp(p, "//localhost/", 12) == 0)
        p += 11; /* file://localhost/path */
    else if (strncmp(p, "//", 2) == 0)
        return NULL; /* another host */
#ifdef _WIN32
    if (p[0] == '/' && isalpha((unsigned char)p[1]) && (p[2] == ':' || p[2] == '|'))
        ++p; /* /C:/path is C:/path */
#endif
    char *path = malloc(strlen(p) + 1), *q = path;
    if (!path)
        return NULL;
    for (; *p; ++p) {
        if (p[0] == '%' && isxdigit((unsigned char)p[1]) && isxdigit((unsigned char)p[2])) {
            *q++ = (char)(hex((unsigned char)p[1]) * 16 + hex((unsigned char)p[2]));
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = 0;
    return path;
}

#ifdef _WIN32
static char *utf8_of(const wchar_t *wide)
{
    int n = WideCharToMultiByte(CP_UTF8, 0, wide, -1, NULL, 0, NULL, NULL);
    char *out = n > 0 ? malloc((size_t)n) : NULL;
    if (out && WideCharToMultiByte(CP_UTF8, 0, wide, -1, out, n, NULL, NULL) <= 0) {
        free(out);
        out = NULL;
    }
    return out;
}

char *resources_beside_binary(void)
{
    HMODULE module = NULL;
    wchar_t wide[32768];
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)(void *)resources_beside_binary, &module))
        return NULL;
    DWORD n = GetModuleFileNameW(module, wide, (DWORD)(sizeof wide / sizeof *wide));
    if (n == 0 || n >= sizeof wide / sizeof *wide)
        return NULL;
    char *file = utf8_of(wide);
    if (!file)
        return NULL;
    char *slash = strrchr(file, '\\');
    char *alt = strrchr(file, '/');
    slash = alt > slash ? alt : slash;
    if (slash)
        *slash = 0;
    char *path = malloc(strlen(file) + 20);
    if (path)
        sprintf(path, "%s\\..\\..\\resources", file);
    free(file);
    return path;
}

FILE *resources_open(const char *folder, const char *name)
{
    size_t n = strlen(folder) + strlen(name) + 2;
    char *path = malloc(n);
    if (!path)
        return NULL;
    snprintf(path, n, "%s/%s", folder, name);
    int wn = MultiByteToWideChar(CP_UTF8, 0, path, -1, NULL, 0);
    wchar_t *wide = wn > 0 ? malloc((size_t)wn * sizeof *wide) : NULL;
    FILE *f = NULL;
    if (wide && MultiByteToWideChar(CP_UTF8, 0, path, -1, wide, wn) > 0)
        f = _wfopen(wide, L"rb");
    free(wide);
    free(path);
    return f;
}
#else
char *resources_beside_binary(void)
{
    Dl_info info;
    if (!dladdr((void *)resources_beside_binary, &info) || !info.dli_fname)
        return NULL;
    char *file = realpath(info.dli_fname, NULL); /* dli_fname may be relative to the working folder */
    if (!file)
        return NULL;
    char *slash = strrchr(file, '/');
    if (slash)
        *slash = 0;
    char *path = malloc(strlen(file) + 20);
    if (path)
        sprintf(path, "%s/../../resources", file);
    free(file);
    return path;
}

FILE *resources_open(const char *folder, const char *name)
{
    size_t n = strlen(folder) + strlen(name) + 2;
    char *path = malloc(n);
    if (!path)
        return NULL;
    snprintf(path, n, "%s/%s", folder, name);
    FILE *f = fopen(path, "rb");
    free(path);
    return f;
}
#endif
