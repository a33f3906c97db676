/* host_common.h: what the tests' C hosts (fmi2_host.c, fmi_spec_host.c, unload_host.c)
   share. Each defines HOST_NAME, the prefix of its messages, before including this. */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

/* Print "HOST_NAME: <message>" on stderr and end the host with exit status 1. */
static void fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fputs(HOST_NAME ": ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(1);
}

#endif
