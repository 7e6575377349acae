/*
 * dss_parse.h - the lexical layer of the OpenDSS importer: reads a tree of
 * OpenDSS script files (Master.dss and whatever it redirects to) and hands
 * out one command at a time, already split into parameters.
 *
 * What it knows of OpenDSS syntax (case-insensitive throughout), as
 * OpenDSS's own parser (ParserDel.pas) reads it:
 *   - comments: '!' and '//' anywhere outside a quote end the line; a line
 *     starting with slash-star opens a block comment that ends with the line
 *     holding star-slash, both skipped whole;
 *   - tokens separated by blanks, tabs, ',' or '='; a token followed by '='
 *     names the property the next token is the value of, else it is a
 *     positional value; a token starting with '"', '\'', '(', '[' or '{'
 *     runs to the first matching closer (no nesting; to the end of the line
 *     when there is none), so "l(r:a-b)" inside a name is part of it; the
 *     opening character is kept so that callers can evaluate in-line RPN;
 *   - an empty value ("a=,", ",,") ends the command, as OpenDSS stops there;
 *   - a line starting with '~', "more" or "m" continues the previous
 *     command (dss_cmd_t.continuation).
 * It does not know what commands mean: opendss.c interprets them and calls
 * dss_reader_push for Redirect / Compile.
 */
#ifndef RESIL_DSS_PARSE_H
#define RESIL_DSS_PARSE_H

#include <stddef.h>

typedef struct {
    char *name;  /* lower-cased property name, NULL for a positional value */
    char *value; /* text without its grouping characters ("" when empty) */
    char group;  /* the opening group character ('"', '\'', '(', '[', '{') or 0 */
} dss_param_t;

/* One command. Every string belongs to the reader and stays valid until the
 * next dss_reader_next call. */
typedef struct {
    const char *file;   /* path of the file the command is in */
    int line;           /* 1-based line number in that file */
    int continuation;   /* 1 for a '~' / "more" line: params continue the last command */
    const char *verb;   /* lower-cased first word; NULL for continuations and for a
                           first word of the form name=value (then it is params[0]) */
    size_t n_params;
    dss_param_t *params;
} dss_cmd_t;

typedef struct dss_reader_t dss_reader_t;

/* Opens the entry file. Every file read later (Redirect, Compile,
 * Buscoords) must lie under the model's tree - the parent of the entry
 * file's folder, symbolic links resolved - unless allow_outside. Returns NULL with a message in err when
 * it cannot be read. Caller owns the result (dss_reader_destroy). */
dss_reader_t *dss_reader_new (const char *path, int allow_outside, char *err, size_t err_len);

/* 0 when the file at path may be read (dss_reader_new), else -1 naming
 * the folder it lies outside; no byte of it is read either way. */
int dss_reader_confine (const dss_reader_t *self, const char *path, char *err, size_t err_len);

/* Frees the reader and every file it holds; sets *self_p to NULL. Safe on NULL. */
void dss_reader_destroy (dss_reader_t **self_p);

/* Reads the next command into cmd. Returns 1 when a command was read, 0 at
 * the end of the entry file, -1 on a lexical error (message "file:line:
 * reason" in err). When an included file ends, reading resumes in the file
 * that included it. */
int dss_reader_next (dss_reader_t *self, dss_cmd_t *cmd, char *err, size_t err_len);

/* Resolves a file name as OpenDSS does: relative to its current folder
 * (that of the entry file, of the file being redirected, or of the last
 * file compiled, see dss_reader_push), with '\' taken as '/', ".dss" tried
 * after a name without an extension, and, when the exact name does not
 * exist, a case-insensitive match in that folder (scripts written on
 * Windows rarely match the case of their files). Writes the path to out. 0
 * when the file exists, -1 otherwise (out then holds the unmatched path,
 * for messages). */
int dss_reader_resolve (const dss_reader_t *self, const char *name, char *out, size_t out_len);

/* Starts reading the named file (resolved as above) before the rest of the
 * current one. The current folder becomes the file's; after a Redirect
 * (compile 0) it returns to what it was when the file ends, after a Compile
 * (compile 1) it stays. -1 with "file:line: reason" in err when it does not
 * exist or includes nest deeper than 32 (a file that redirects to itself). */
int dss_reader_push (dss_reader_t *self, const char *name, int at_line, int compile, char *err,
                     size_t err_len);

/* OpenDSS's CD: makes dir (relative to the current folder) the current
 * folder. 0, or -1 when it is not a folder. */
int dss_reader_chdir (dss_reader_t *self, const char *dir);

/* Splits line (modified in place) into at most max fields the way the
 * OpenDSS parser splits tokens: separated by blanks, tabs and commas (",,"
 * is an empty field), quotes and brackets removed, ending at a comment.
 * Returns the number of fields; out[i] point into line. */
int dss_split_fields (char *line, char **out, int max);

/* Number of files opened so far, the entry file included. */
unsigned dss_reader_files (const dss_reader_t *self);

#endif
