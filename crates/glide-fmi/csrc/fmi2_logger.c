/* The FMI 2 logger is variadic (printf-style); Rust cannot define one, so this shim formats the message
   and hands it to Rust. Also the memory callbacks FMI 2 asks the importer for. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

extern void glide_fmi2_log_message(void *env, const char *instance, int status, const char *category,
                                   const char *message);

void glide_fmi2_logger(void *env, const char *instance, int status, const char *category,
                       const char *message, ...) {
    char buf[2048];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message ? message : "", ap);
    va_end(ap);
    glide_fmi2_log_message(env, instance, status, category, buf);
}

void *glide_fmi2_calloc(size_t n, size_t size) { return calloc(n, size); }

void glide_fmi2_free(void *p) { free(p); }
