/*
 * test_fileio.c - file_read (util/fileio.h): empty files, files at and
 * across the sizes where the first buffer fills and grows, bytes kept
 * exactly (NUL bytes included), and the messages for a missing path and a
 * directory, which name the path.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "fileio.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char s_dir[256];

static int s_setup (void **state)
{
    (void) state;
    const char *tmp = getenv ("TMPDIR");
    snprintf (s_dir, sizeof s_dir, "%s/resil-test-fileio-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    return mkdtemp (s_dir) ? 0 : -1;
}

static int s_teardown (void **state)
{
    (void) state;
    char cmd[512];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    return system (cmd) == 0 ? 0 : -1;
}

/* Writes n bytes of a pattern that repeats only every 251 bytes and has
 * NUL bytes in it, to s_dir/name; the path goes into path. */
static void s_write (const char *name, size_t n, char *path, size_t len)
{
    snprintf (path, len, "%s/%s", s_dir, name);
    FILE *f = fopen (path, "wb");
    assert_non_null (f);
    for (size_t i = 0; i < n; i++)
        assert_int_equal (fputc ((int) ((i * 7) % 251), f), (int) ((i * 7) % 251));
    assert_int_equal (fclose (f), 0);
}

static void s_read_back (size_t n)
{
    char name[64], path[512], err[512] = "";
    snprintf (name, sizeof name, "pattern-%zu", n);
    s_write (name, n, path, sizeof path);
    size_t len = (size_t) -1;
    char *buf = file_read (path, &len, err, sizeof err);
    if (!buf)
        fail_msg ("%zu bytes: %s", n, err);
    assert_int_equal (len, n);
    for (size_t i = 0; i < n; i++)
        if ((unsigned char) buf[i] != (i * 7) % 251)
            fail_msg ("%zu bytes: byte %zu is %d", n, i, (unsigned char) buf[i]);
    assert_int_equal (buf[n], '\0');
    free (buf);
}

static void test_empty (void **state)
{
    (void) state;
    char path[512], err[512] = "";
    s_write ("empty", 0, path, sizeof path);
    size_t len = 99;
    char *buf = file_read (path, &len, err, sizeof err);
    assert_non_null (buf);
    assert_int_equal (len, 0);
    assert_string_equal (buf, "");
    free (buf);
}

/* The first buffer is 64 KiB with room for the NUL: sizes on both sides of
 * where it fills, of the first doubling, and well beyond (200 KB). */
static void test_sizes (void **state)
{
    (void) state;
    static const size_t sizes[] = {1,      2,      251,    4095,   4096,   65534,
                                   65535,  65536,  65537,  131071, 131072, 131073,
                                   200000, 262143, 262144, 1000003};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
        s_read_back (sizes[i]);
}

static void test_text_with_nul (void **state)
{
    (void) state;
    char path[512], err[512] = "";
    snprintf (path, sizeof path, "%s/nul.txt", s_dir);
    FILE *f = fopen (path, "wb");
    assert_non_null (f);
    assert_int_equal (fwrite ("ab\0cd\n", 1, 6, f), 6);
    fclose (f);
    size_t len = 0;
    char *buf = file_read (path, &len, err, sizeof err);
    assert_non_null (buf);
    assert_int_equal (len, 6);
    assert_memory_equal (buf, "ab\0cd\n", 7); /* and the NUL after it */
    free (buf);
    /* len_out may be NULL. */
    buf = file_read (path, NULL, err, sizeof err);
    assert_non_null (buf);
    assert_string_equal (buf, "ab");
    free (buf);
}

static void test_missing (void **state)
{
    (void) state;
    char path[512], err[512] = "";
    snprintf (path, sizeof path, "%s/no/such/file.json", s_dir);
    size_t len = 42;
    assert_null (file_read (path, &len, err, sizeof err));
    assert_int_equal (len, 42);
    char want[700];
    snprintf (want, sizeof want, "cannot open %s: No such file or directory", path);
    assert_string_equal (err, want);
    /* A relative path is named as given. */
    assert_null (file_read ("no-such-study.json", NULL, err, sizeof err));
    assert_string_equal (err, "cannot open no-such-study.json: No such file or directory");
    /* No error buffer: still NULL, nothing written anywhere. */
    assert_null (file_read (path, NULL, NULL, 0));
}

static void test_directory (void **state)
{
    (void) state;
    char err[512] = "";
    size_t len = 42;
    assert_null (file_read (s_dir, &len, err, sizeof err));
    assert_int_equal (len, 42);
    char want[700];
    snprintf (want, sizeof want, "cannot read %s: not a regular file", s_dir);
    assert_string_equal (err, want);
}

/* A device is refused before a byte is read: /dev/zero would never end
 * (issue 10: an OpenDSS Redirect to it grew the importer to 2.7 GB). */
static void test_device (void **state)
{
    (void) state;
    char err[512] = "";
    assert_null (file_read ("/dev/zero", NULL, err, sizeof err));
    assert_string_equal (err, "cannot read /dev/zero: not a regular file");
}

/* A FIFO with no writer is refused at once, not waited on. */
static void test_fifo (void **state)
{
    (void) state;
    char path[300], err[512] = "", want[400];
    snprintf (path, sizeof path, "%s/fifo", s_dir);
    assert_int_equal (mkfifo (path, 0600), 0);
    assert_null (file_read (path, NULL, err, sizeof err));
    snprintf (want, sizeof want, "cannot read %s: not a regular file", path);
    assert_string_equal (err, want);
    assert_null (file_open (path, err, sizeof err));
    assert_string_equal (err, want);
    unlink (path);
}

/* A short error buffer gets the start of the message, terminated. */
static void test_short_err (void **state)
{
    (void) state;
    char err[12];
    memset (err, 'x', sizeof err);
    assert_null (file_read ("/no/such/dir/at/all", NULL, err, sizeof err));
    assert_string_equal (err, "cannot open");
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_empty),
        cmocka_unit_test (test_sizes),
        cmocka_unit_test (test_text_with_nul),
        cmocka_unit_test (test_missing),
        cmocka_unit_test (test_directory),
        cmocka_unit_test (test_device),
        cmocka_unit_test (test_fifo),
        cmocka_unit_test (test_short_err),
    };
    return cmocka_run_group_tests (tests, s_setup, s_teardown);
}
