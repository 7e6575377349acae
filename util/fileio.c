/*
 * fileio.c - whole-file reading (fileio.h).
 */
#include "fileio.h"
#include "errmsg.h"

#include <errno.h>
#include <fcntl.h>
#include <unistd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

FILE *file_open (const char *path, char *err, size_t err_len)
{
    /* O_NONBLOCK only so that opening a FIFO does not wait for a writer;
     * a regular file is read blocking as usual. */
    int fd = open (path, O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) {
        err_set (err, err_len, "cannot open %s: %s", path, strerror (errno));
        return NULL;
    }
    struct stat st;
    if (fstat (fd, &st) != 0 || !S_ISREG (st.st_mode)) {
        close (fd);
        err_set (err, err_len, "cannot read %s: not a regular file", path);
        return NULL;
    }
    int fl = fcntl (fd, F_GETFL);
    FILE *f = fl >= 0 && fcntl (fd, F_SETFL, fl & ~O_NONBLOCK) == 0 ? fdopen (fd, "rb") : NULL;
    if (!f) {
        err_set (err, err_len, "cannot open %s: %s", path, strerror (errno));
        close (fd);
    }
    return f;
}

char *file_read (const char *path, size_t *len_out, char *err, size_t err_len)
{
    FILE *f = file_open (path, err, err_len);
    if (!f)
        return NULL;
    struct stat st;
    if (fstat (fileno (f), &st) != 0) {
        int e = errno;
        fclose (f);
        err_set (err, err_len, "cannot read %s: %s", path, strerror (e));
        return NULL;
    }
    if ((unsigned long long) st.st_size > FILE_READ_MAX) {
        fclose (f);
        err_set (err, err_len, "cannot read %s: %lld bytes, more than the %zu a file may have",
                 path, (long long) st.st_size, FILE_READ_MAX);
        return NULL;
    }
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc (cap);
    while (buf) {
        if (len > FILE_READ_MAX) { /* it grew while being read */
            free (buf);
            fclose (f);
            err_set (err, err_len, "cannot read %s: more than the %zu bytes a file may have",
                     path, FILE_READ_MAX);
            return NULL;
        }
        size_t got = fread (buf + len, 1, cap - len - 1, f);
        len += got;
        if (got == 0)
            break;
        if (cap - len - 1 == 0) {
            char *grown = cap <= ((size_t) -1) / 2 ? realloc (buf, cap * 2) : NULL;
            if (!grown) {
                free (buf);
                buf = NULL;
                break;
            }
            buf = grown;
            cap *= 2;
        }
    }
    if (!buf) {
        fclose (f);
        err_set (err, err_len, "cannot read %s: out of memory", path);
        return NULL;
    }
    if (ferror (f)) {
        int e = errno;
        fclose (f);
        free (buf);
        err_set (err, err_len, "cannot read %s: %s", path, strerror (e ? e : EIO));
        return NULL;
    }
    fclose (f);
    buf[len] = '\0';
    if (len_out)
        *len_out = len;
    return buf;
}

int file_mkdirs (const char *path)
{
    char buf[4096];
    size_t n = strlen (path);
    if (n == 0 || n >= sizeof buf) {
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy (buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] != '/' && buf[i] != '\0')
            continue;
        char c = buf[i];
        buf[i] = '\0';
        if (mkdir (buf, 0777) != 0 && errno != EEXIST)
            return -1;
        buf[i] = c;
    }
    struct stat st;
    if (stat (path, &st) != 0)
        return -1;
    if (!S_ISDIR (st.st_mode)) {
        errno = ENOTDIR;
        return -1;
    }
    return 0;
}
