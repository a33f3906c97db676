/* resource.c: see resource.h. The only platform-dependent code of the glue: a folder test
   and opening a file by a UTF-8 path (wide-character calls on Windows). */
#if !defined(_WIN32)
#define _POSIX_C_SOURCE 200809L
#endif

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#if defined(_WIN32)
#include <windows.h>
#endif

#include "resource.h"

/* The file of the resources folder that names the build (orchestration/native_build.py
   RESOURCE_NOTE), and the most of it read. */
#define BUILD_NOTE "build.txt"
#define BUILD_NOTE_LIMIT (64L * 1024)

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Percent-decode text in place (a '%' not followed by two hex digits stays as it is). */
static void percent_decode(char *text)
{
    char *in = text, *out = text;
    while (*in != '\0') {
        if (in[0] == '%' && hex_digit(in[1]) >= 0 && hex_digit(in[2]) >= 0) {
            *out++ = (char)(hex_digit(in[1]) * 16 + hex_digit(in[2]));
            in += 3;
        } else {
            *out++ = *in++;
        }
    }
    *out = '\0';
}

static int starts_with_ignoring_case(const char *text, const char *prefix)
{
    for (; *prefix != '\0'; text++, prefix++) {
        char c = *text;
        if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
        if (c != *prefix) return 0;
    }
    return 1;
}

#if defined(_WIN32)
static wchar_t *wide(const char *path)
{
    const int count = MultiByteToWideChar(CP_UTF8, 0, path, -1, NULL, 0);
    wchar_t *text = count > 0 ? malloc(sizeof(wchar_t) * (size_t)count) : NULL;
    if (text != NULL && MultiByteToWideChar(CP_UTF8, 0, path, -1, text, count) != count) {
        free(text);
        return NULL;
    }
    return text;
}

static int is_folder(const char *path)
{
    wchar_t *name = wide(path);
    const DWORD attributes = name != NULL ? GetFileAttributesW(name) : INVALID_FILE_ATTRIBUTES;
    free(name);
    return attributes != INVALID_FILE_ATTRIBUTES && (attributes & FILE_ATTRIBUTE_DIRECTORY);
}

static FILE *open_file(const char *path)
{
    wchar_t *name = wide(path);
    FILE *file = name != NULL ? _wfopen(name, L"rb") : NULL;
    free(name);
    return file;
}
#else
static int is_folder(const char *path)
{
    struct stat status;
    return stat(path, &status) == 0 && S_ISDIR(status.st_mode);
}

static FILE *open_file(const char *path)
{
    return fopen(path, "rb");
}
#endif

/* Whether the file holds the GUID (the build note of this build). */
static int names_guid(const char *path, const char *guid)
{
    FILE *file = open_file(path);
    char *text = NULL;
    long length = -1;
    int found = 0;
    if (file == NULL) return 0;
    if (fseek(file, 0, SEEK_END) == 0) length = ftell(file);
    if (length >= 0 && length <= BUILD_NOTE_LIMIT && fseek(file, 0, SEEK_SET) == 0) {
        text = malloc((size_t)length + 1);
    }
    if (text != NULL) {
        length = (long)fread(text, 1, (size_t)length, file);
        text[length] = '\0';
        found = strstr(text, guid) != NULL;
    }
    free(text);
    fclose(file);
    return found;
}

/* The local path of a file: URI (decoded in place from `path`, a copy of the URI), or NULL
   with the reason. */
static char *local_path(char *uri, const char **reason)
{
    char *path;
    if (!starts_with_ignoring_case(uri, "file:")) {
        *reason = "only file: URIs are supported";
        return NULL;
    }
    path = uri + 5;
    if (path[0] == '/' && path[1] == '/') {  /* an authority: empty or localhost */
        char *host = path + 2, *end = strchr(host, '/');
        if (end == NULL) end = host + strlen(host);
        if (end == host || (end - host == 9 && starts_with_ignoring_case(host, "localhost"))) {
            path = end;
        } else {
#if defined(_WIN32)
            path = host - 2;  /* //server/share: a UNC path */
#else
            *reason = "it names a host, not a local folder";
            return NULL;
#endif
        }
    }
    percent_decode(path);
#if defined(_WIN32)
    if (path[0] == '/' && path[1] != '\0' && path[2] == ':') path++;  /* /C:/... */
#endif
    if (path[0] == '\0') {
        *reason = "it names no folder";
        return NULL;
    }
    return path;
}

int resource_location_ok(const char *uri, const char *guid, char *problem, size_t size)
{
    const char *reason = NULL;
    char *copy, *path, *note;
    size_t length;
    if (uri == NULL) {
        snprintf(problem, size, "resource location is missing (fmuResourceLocation is NULL)");
        return 0;
    }
    copy = malloc(strlen(uri) + 1);
    note = malloc(strlen(uri) + sizeof "/" BUILD_NOTE);
    if (copy == NULL || note == NULL) {
        free(copy);
        free(note);
        snprintf(problem, size, "out of memory");
        return 0;
    }
    strcpy(copy, uri);
    path = local_path(copy, &reason);
    if (path != NULL) {
        length = strlen(path);
        while (length > 1 && (path[length - 1] == '/' || path[length - 1] == '\\')) {
            path[--length] = '\0';
        }
        if (!is_folder(path)) {
            reason = "there is no such folder";
        } else {
            sprintf(note, "%s/" BUILD_NOTE, path);
            if (!names_guid(note, guid)) {
                reason = "it holds no " BUILD_NOTE " of this build: another FMU's or build's "
                         "resources";
            }
        }
    }
    if (reason != NULL) {
        snprintf(problem, size, "resource location '%s' is not a folder of this FMU (%s)", uri,
                 reason);
    }
    free(copy);
    free(note);
    return reason == NULL;
}
