/*
 * dss_parse.c - reads OpenDSS script files and splits them into commands
 * (see dss_parse.h for the syntax it accepts). Files are read whole, one
 * frame per open file on a stack, so that Redirect behaves like OpenDSS: the
 * included file runs to its end, then the including file continues.
 */
#include "dss_parse.h"
#include "errmsg.h"
#include "fileio.h"
#include "vec.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#define DSS_MAX_DEPTH 32

typedef struct {
    const char *path; /* owned by the reader's path list */
    char *buf;
    size_t len, pos;
    int line;
    int in_block; /* inside a block comment */
} frame_t;

struct dss_reader_t {
    frame_t stack[DSS_MAX_DEPTH];
    int depth;
    char **paths; /* every file opened, kept so dss_cmd_t.file stays valid */
    unsigned n_paths;
    size_t cap_paths;
    char *linebuf;
    size_t line_cap;
    dss_param_t *params;
    size_t cap_params;
    char last_dir[4096];
    char root[4096];  /* the entry file's folder, resolved: files must lie under it */
    int allow_outside;
};

static void s_dirname (const char *path, char *out, size_t out_len)
{
    const char *slash = strrchr (path, '/');
    if (!slash)
        snprintf (out, out_len, ".");
    else if (slash == path)
        snprintf (out, out_len, "/");
    else
        snprintf (out, out_len, "%.*s", (int) (slash - path), path);
}

static int s_open_frame (dss_reader_t *self, const char *path, char *err, size_t err_len)
{
    if (VEC_RESERVE (self->paths, self->cap_paths, (size_t) self->n_paths + 1) != 0)
        return err_fail (err, err_len, "%s: out of memory", path);
    char *copy = strdup (path);
    if (!copy)
        return err_fail (err, err_len, "%s: out of memory", path);
    size_t len = 0;
    char *buf = file_read (path, &len, err, err_len);
    if (!buf) {
        free (copy);
        return -1;
    }
    self->paths[self->n_paths++] = copy;
    frame_t *fr = &self->stack[self->depth++];
    memset (fr, 0, sizeof *fr);
    fr->path = copy;
    fr->buf = buf;
    fr->len = len;
    /* A UTF-8 byte-order mark is not part of the first command. */
    if (len >= 3 && (unsigned char) buf[0] == 0xEF && (unsigned char) buf[1] == 0xBB
        && (unsigned char) buf[2] == 0xBF)
        fr->pos = 3;
    s_dirname (copy, self->last_dir, sizeof self->last_dir);
    return 0;
}

dss_reader_t *dss_reader_new (const char *path, int allow_outside, char *err, size_t err_len)
{
    if (!path || !*path) {
        err_set (err, err_len, "OpenDSS: no master file given");
        return NULL;
    }
    dss_reader_t *self = calloc (1, sizeof *self);
    if (!self) {
        err_set (err, err_len, "%s: out of memory", path);
        return NULL;
    }
    self->allow_outside = allow_outside;
    char real[PATH_MAX];
    if (!realpath (path, real)) {
        err_set (err, err_len, "cannot open %s: %s", path, strerror (errno));
        dss_reader_destroy (&self);
        return NULL;
    }
    /* The model's tree: the Master's folder and its parent, since models
     * share files one level up (the IEEE test feeders of the OpenDSS
     * distribution all Redirect ../IEEELineCodes.DSS). */
    char dir[4096];
    s_dirname (real, dir, sizeof dir);
    s_dirname (dir, self->root, sizeof self->root);
    if (s_open_frame (self, path, err, err_len) != 0) {
        dss_reader_destroy (&self);
        return NULL;
    }
    return self;
}

int dss_reader_confine (const dss_reader_t *self, const char *path, char *err, size_t err_len)
{
    if (self->allow_outside)
        return 0;
    char real[PATH_MAX];
    if (!realpath (path, real))
        return err_fail (err, err_len, "cannot open %s: %s", path, strerror (errno));
    size_t n = strlen (self->root);
    bool inside = strcmp (self->root, "/") == 0
                  || (strncmp (real, self->root, n) == 0 && real[n] == '/');
    if (!inside)
        return err_fail (err, err_len,
                         "%s lies outside the model's folder %s (resil import opendss "
                         "--allow-outside reads it anyway)", path, self->root);
    return 0;
}

void dss_reader_destroy (dss_reader_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    dss_reader_t *self = *self_p;
    for (int i = 0; i < self->depth; i++)
        free (self->stack[i].buf);
    for (unsigned i = 0; i < self->n_paths; i++)
        free (self->paths[i]);
    free (self->paths);
    free (self->linebuf);
    free (self->params);
    free (self);
    *self_p = NULL;
}

unsigned dss_reader_files (const dss_reader_t *self)
{
    return self ? self->n_paths : 0;
}

int dss_reader_resolve (const dss_reader_t *self, const char *name, char *out, size_t out_len)
{
    char norm[4096];
    snprintf (norm, sizeof norm, "%s", name);
    for (char *p = norm; *p; p++)
        if (*p == '\\')
            *p = '/';
    const char *dir = self->depth > 0 ? NULL : self->last_dir;
    char dirbuf[4096];
    if (!dir) {
        s_dirname (self->stack[self->depth - 1].path, dirbuf, sizeof dirbuf);
        dir = dirbuf;
    }
    if (norm[0] == '/')
        snprintf (out, out_len, "%s", norm);
    else
        snprintf (out, out_len, "%s/%s", dir, norm);
    if (access (out, R_OK) == 0)
        return 0;

    /* Case-insensitive fallback on the last path component. */
    char folder[4096];
    s_dirname (out, folder, sizeof folder);
    const char *base = strrchr (out, '/');
    base = base ? base + 1 : out;
    char want[1024];
    snprintf (want, sizeof want, "%s", base);
    DIR *d = opendir (folder);
    if (!d)
        return -1;
    struct dirent *de;
    int found = -1;
    while ((de = readdir (d)) != NULL)
        if (strcasecmp (de->d_name, want) == 0) {
            snprintf (out, out_len, "%s/%s", folder, de->d_name);
            found = 0;
            break;
        }
    closedir (d);
    return found;
}

int dss_reader_push (dss_reader_t *self, const char *name, int at_line, char *err, size_t err_len)
{
    const char *from = self->depth > 0 ? self->stack[self->depth - 1].path : "?";
    if (!name || !*name)
        return err_fail (err, err_len, "%s:%d: Redirect/Compile without a file name", from,
                         at_line);
    if (self->depth >= DSS_MAX_DEPTH)
        return err_fail (err, err_len,
                         "%s:%d: files nest deeper than %d (a file that redirects to itself?)",
                         from, at_line, DSS_MAX_DEPTH);
    char path[4096];
    if (dss_reader_resolve (self, name, path, sizeof path) != 0)
        return err_fail (err, err_len,
                         "%s:%d: redirected file '%s' does not exist (looked for %s)", from,
                         at_line, name, path);
    char sub[4200];
    if (dss_reader_confine (self, path, sub, sizeof sub) != 0
        || s_open_frame (self, path, sub, sizeof sub) != 0)
        return err_fail (err, err_len, "%s:%d: %s", from, at_line, sub);
    return 0;
}

static int s_is_space (char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

static int s_is_sep (char c)
{
    return s_is_space (c) || c == ',';
}

static char s_closer (char c)
{
    switch (c) {
    case '"': return '"';
    case '\'': return '\'';
    case '(': return ')';
    case '[': return ']';
    case '{': return '}';
    default: return 0;
    }
}

static int s_add_param (dss_reader_t *self, size_t *n, char *name, char *value, char group)
{
    if (VEC_RESERVE (self->params, self->cap_params, *n + 1) != 0)
        return -1;
    self->params[*n].name = name;
    self->params[*n].value = value;
    self->params[*n].group = group;
    (*n)++;
    return 0;
}

/* Reads a value at s[*i]: a group (returns its inside, group char in *group)
 * or a bare word up to a separator or comment. NUL-terminates it in place.
 * -1 when a group is not closed on this line. */
static int s_read_value (char *s, size_t *i, char **out, char *group)
{
    char open = s[*i], close = s_closer (open);
    if (close) {
        int nest = 1;
        size_t j = *i + 1;
        for (; s[j]; j++) {
            if (s[j] == close && (close == open || --nest == 0))
                break;
            if (close != open && s[j] == open)
                nest++;
        }
        if (!s[j])
            return -1;
        s[j] = '\0';
        *out = s + *i + 1;
        *group = open;
        *i = j + 1;
        return 0;
    }
    size_t start = *i;
    while (s[*i] && !s_is_sep (s[*i]) && s[*i] != '!')
        (*i)++;
    *group = 0;
    *out = s + start;
    if (s[*i]) {
        /* A '!' stays the terminator so that the caller stops there: the
         * rest of the line is a comment. */
        char c = s[*i];
        s[*i] = '\0';
        if (c != '!')
            (*i)++;
    }
    return 0;
}

/* Splits one line into cmd. 0, 1 when the line holds no command, -1 on a
 * lexical error. */
static int s_tokenize (dss_reader_t *self, char *s, dss_cmd_t *cmd, char *err, size_t err_len)
{
    size_t i = 0, n = 0;
    int first = 1;
    char open = 0;
    cmd->verb = NULL;
    cmd->continuation = 0;
    for (;;) {
        while (s[i] && s_is_sep (s[i]))
            i++;
        if (!s[i] || s[i] == '!' || (s[i] == '/' && s[i + 1] == '/'))
            break;
        if (first && s[i] == '~') {
            cmd->continuation = 1;
            first = 0;
            i++;
            continue;
        }
        char *tok = NULL, group = 0;
        open = s[i];
        if (s_closer (open)) {
            if (s_read_value (s, &i, &tok, &group) != 0)
                goto unterminated;
            if (s_add_param (self, &n, NULL, tok, group) != 0)
                goto oom;
            first = 0;
            continue;
        }
        /* A bare word: a name if '=' follows, else a positional value. */
        size_t start = i;
        while (s[i] && !s_is_sep (s[i]) && s[i] != '=' && s[i] != '!')
            i++;
        size_t end = i, j = i;
        while (s[j] && s_is_space (s[j]))
            j++;
        if (s[j] == '=') {
            s[end] = '\0';
            char *name = s + start;
            for (char *p = name; *p; p++)
                *p = (char) tolower ((unsigned char) *p);
            i = j + 1;
            while (s[i] && s_is_space (s[i]))
                i++;
            char *val = s + i;
            if (s[i] && s[i] != ',' && s[i] != '!') {
                open = s[i];
                if (s_read_value (s, &i, &val, &group) != 0)
                    goto unterminated;
            } else {
                val = (char *) "";
                if (s[i] == ',')
                    i++;
            }
            if (s_add_param (self, &n, name, val, group) != 0)
                goto oom;
        } else {
            char c = s[end];
            s[end] = '\0';
            tok = s + start;
            i = (c && c != '!') ? end + 1 : end;
            if (first && !cmd->continuation) {
                for (char *p = tok; *p; p++)
                    *p = (char) tolower ((unsigned char) *p);
                if (strcmp (tok, "more") == 0 || strcmp (tok, "m") == 0)
                    cmd->continuation = 1;
                else
                    cmd->verb = tok;
            } else if (s_add_param (self, &n, NULL, tok, 0) != 0)
                goto oom;
        }
        first = 0;
    }
    cmd->n_params = n;
    cmd->params = self->params;
    return (cmd->verb || cmd->continuation || n > 0) ? 0 : 1;
unterminated:
    return err_fail (err, err_len, "%s:%d: unterminated %c%c: the value is not closed on its line",
                     cmd->file, cmd->line, open, s_closer (open));
oom:
    return err_fail (err, err_len, "%s:%d: out of memory", cmd->file, cmd->line);
}

int dss_reader_next (dss_reader_t *self, dss_cmd_t *cmd, char *err, size_t err_len)
{
    while (self->depth > 0) {
        frame_t *fr = &self->stack[self->depth - 1];
        if (fr->pos >= fr->len) {
            free (fr->buf);
            fr->buf = NULL;
            s_dirname (fr->path, self->last_dir, sizeof self->last_dir);
            self->depth--;
            continue;
        }
        const char *start = fr->buf + fr->pos;
        const char *nl = memchr (start, '\n', fr->len - fr->pos);
        size_t llen = nl ? (size_t) (nl - start) : fr->len - fr->pos;
        fr->pos += llen + (nl ? 1 : 0);
        fr->line++;
        if (VEC_RESERVE (self->linebuf, self->line_cap, llen + 1) != 0)
            return err_fail (err, err_len, "%s:%d: out of memory", fr->path, fr->line);
        memcpy (self->linebuf, start, llen);
        self->linebuf[llen] = '\0';
        char *s = self->linebuf;
        if (fr->in_block) {
            char *end = strstr (s, "*/");
            if (!end)
                continue;
            fr->in_block = 0;
            s = end + 2;
        }
        char *t = s;
        while (*t && s_is_space (*t))
            t++;
        if (t[0] == '/' && t[1] == '*') {
            char *end = strstr (t + 2, "*/");
            if (!end) {
                fr->in_block = 1;
                continue;
            }
            s = end + 2;
        }
        cmd->file = fr->path;
        cmd->line = fr->line;
        int rc = s_tokenize (self, s, cmd, err, err_len);
        if (rc < 0)
            return -1;
        if (rc == 0)
            return 1;
    }
    return 0;
}
