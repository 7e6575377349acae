/*
 * fileio.h - reading a whole file into memory, the one way the project's
 * importers and loaders do it.
 */
#ifndef RESIL_FILEIO_H
#define RESIL_FILEIO_H

#include <stddef.h>

#include <stdio.h>

/* Opens path for reading only when it is a regular file: a device, a FIFO
 * (without waiting for a writer) or a directory is refused with "cannot
 * read PATH: not a regular file". Returns the stream (fclose), or NULL with
 * "cannot open PATH: reason" in err. For readers that hand a FILE to a
 * library (eccodes); file_read uses it too. */
FILE *file_open (const char *path, char *err, size_t err_len);

/* The largest file file_read takes. */
#define FILE_READ_MAX ((size_t) 1 << 30)

/* Reads the file at path into a new NUL-terminated buffer (the caller owns
 * it and frees it with free). *len_out, when not NULL, gets the length
 * without the NUL. Returns NULL with "cannot open PATH: reason" or
 * "cannot read PATH: reason" in err; a device, a FIFO or a directory ("PATH
 * is not a regular file") and a file over FILE_READ_MAX are refused before
 * a byte is read. A file with a NUL byte is read as is: callers that parse
 * text check for one themselves. */
char *file_read (const char *path, size_t *len_out, char *err, size_t err_len);

/* mkdir -p: creates every missing folder of path (mode 0777 before the
 * umask). 0 when path is a folder afterwards, else -1 with errno set
 * (ENOTDIR when it exists and is something else). */
int file_mkdirs (const char *path);

#endif
