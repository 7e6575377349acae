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
    int restore;  /* Redirect: the current folder returns to saved_cwd at the end */
    char saved_cwd[4096];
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
    char cwd[4096];   /* OpenDSS's current folder: relative names resolve against it */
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

/* Opens path as the next frame. OpenDSS reads a Redirect'ed file in its own
 * folder and returns to the previous one after it; Compile (and the entry
 * file) leave the current folder at the compiled file's. */
static int s_open_frame (dss_reader_t *self, const char *path, int restore, char *err,
                         size_t err_len)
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
    fr->restore = restore;
    snprintf (fr->saved_cwd, sizeof fr->saved_cwd, "%s", self->cwd);
    /* A UTF-8 byte-order mark is not part of the first command. */
    if (len >= 3 && (unsigned char) buf[0] == 0xEF && (unsigned char) buf[1] == 0xBB
        && (unsigned char) buf[2] == 0xBF)
        fr->pos = 3;
    s_dirname (copy, self->cwd, sizeof self->cwd);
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
    if (s_open_frame (self, path, 0, err, err_len) != 0) {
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

int dss_reader_chdir (dss_reader_t *self, const char *dir)
{
    char norm[2048], path[sizeof self->cwd];
    snprintf (norm, sizeof norm, "%s", dir);
    for (char *p = norm; *p; p++)
        if (*p == '\\')
            *p = '/';
    int w = norm[0] == '/' ? snprintf (path, sizeof path, "%s", norm)
                           : snprintf (path, sizeof path, "%.2000s/%s", self->cwd, norm);
    if (w < 0 || (size_t) w >= sizeof path)
        return -1;
    DIR *d = opendir (path);
    if (!d)
        return -1;
    closedir (d);
    snprintf (self->cwd, sizeof self->cwd, "%s", path);
    return 0;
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
    const char *dir = self->cwd;
    if (norm[0] == '/')
        snprintf (out, out_len, "%s", norm);
    else
        snprintf (out, out_len, "%s/%s", dir, norm);
    if (access (out, R_OK) == 0)
        return 0;
    /* OpenDSS tries ".dss" after a name without an extension. */
    const char *last = strrchr (norm, '/');
    if (!strchr (last ? last + 1 : norm, '.')) {
        char with[4200];
        snprintf (with, sizeof with, "%s.dss", out);
        if (access (with, R_OK) == 0) {
            snprintf (out, out_len, "%s", with);
            return 0;
        }
        if (strlen (with) < out_len)
            snprintf (out, out_len, "%s", with);
    }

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

int dss_reader_push (dss_reader_t *self, const char *name, int at_line, int compile, char *err,
                     size_t err_len)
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
        || s_open_frame (self, path, !compile, sub, sizeof sub) != 0)
        return err_fail (err, err_len, "%s:%d: %s", from, at_line, sub);
    return 0;
}

/* OpenDSS's parser (ParserDel.pas): white space is blank and tab (a
 * carriage return too, for files written on Windows); ',' and '=' are
 * delimiters; '!' and "//" start a comment anywhere outside a quote. */
static int s_is_space (char c)
{
    return c == ' ' || c == '\t' || c == '\r';
}

static int s_is_delim (char c)
{
    return c == ',' || c == '=';
}

static int s_is_comment (const char *s)
{
    return s[0] == '!' || (s[0] == '/' && s[1] == '/');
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

/* One token at s[*i], as OpenDSS's GetToken reads it: a quote or bracket
 * at the start runs to the first matching closer (no nesting; to the end of
 * the line when there is none); anything else runs to the next delimiter,
 * white space or comment. Then white space and one delimiter are skipped;
 * *delim gets that delimiter (or ' '), *comment is set when the token
 * stopped at a comment. The token is NUL-terminated in place. */
static char *s_token (char *s, size_t *i, char *group, char *delim, int *comment)
{
    char *tok;
    *group = 0;
    *delim = ' ';
    char close = s_closer (s[*i]);
    if (close) {
        *group = s[*i];
        size_t j = *i + 1;
        while (s[j] && s[j] != close)
            j++;
        tok = s + *i + 1;
        if (s[j]) {
            s[j] = '\0';
            *i = j + 1;
        } else
            *i = j;
    } else {
        size_t j = *i;
        while (s[j] && !s_is_space (s[j]) && !s_is_delim (s[j]) && !s_is_comment (s + j))
            j++;
        tok = s + *i;
        if (s[j] && s_is_comment (s + j)) {
            *comment = 1;
            s[j] = '\0';
            *i = j;
            return tok;
        }
        if (s_is_delim (s[j])) {
            *delim = s[j];
            s[j] = '\0';
            *i = j + 1;
            while (s[*i] && s_is_space (s[*i]))
                (*i)++;
            return tok;
        }
        if (s[j]) {
            s[j] = '\0';
            j++;
        }
        *i = j;
    }
    while (s[*i] && s_is_space (s[*i]))
        (*i)++;
    if (s_is_delim (s[*i])) {
        *delim = s[*i];
        (*i)++;
        while (s[*i] && s_is_space (s[*i]))
            (*i)++;
    }
    return tok;
}

int dss_split_fields (char *line, char **out, int max)
{
    size_t i = 0;
    int n = 0, comment = 0;
    while (line[i] && s_is_space (line[i]))
        i++;
    while (line[i] && !comment && n < max) {
        char group, delim;
        out[n++] = s_token (line, &i, &group, &delim, &comment);
    }
    /* A line that is only a comment has no fields. */
    if (n == 1 && !out[0][0] && comment)
        n = 0;
    return n;
}

/* Splits one line into cmd as OpenDSS's GetNextParam does: a token followed
 * by '=' names the property whose value is the next token; the line ends at
 * its end, at a comment, or at the first empty value (OpenDSS stops editing
 * there). 0, or 1 when the line holds no command. */
static int s_tokenize (dss_reader_t *self, char *s, dss_cmd_t *cmd, char *err, size_t err_len)
{
    size_t i = 0, n = 0;
    int first = 1, comment = 0;
    cmd->verb = NULL;
    cmd->continuation = 0;
    while (s[i] && s_is_space (s[i]))
        i++;
    if (s[i] == '~') {
        /* "~" is a command word of its own; "~bus1=x" is read as "~ bus1=x". */
        cmd->continuation = 1;
        first = 0;
        i++;
        while (s[i] && s_is_space (s[i]))
            i++;
    }
    while (s[i] && !comment) {
        char group = 0, delim = ' ', g2 = 0;
        char *tok = s_token (s, &i, &group, &delim, &comment);
        char *name = NULL, *value = tok;
        if (delim == '=') {
            name = tok;
            for (char *p = name; *p; p++)
                *p = (char) tolower ((unsigned char) *p);
            value = comment ? (char *) "" : s_token (s, &i, &g2, &delim, &comment);
            group = g2;
        }
        if (!value[0])
            break; /* an empty value, quoted or not, ends the command */
        if (first && !name && !group) {
            first = 0;
            for (char *p = value; *p; p++)
                *p = (char) tolower ((unsigned char) *p);
            if (strcmp (value, "more") == 0 || strcmp (value, "m") == 0
                || strcmp (value, "~") == 0)
                cmd->continuation = 1;
            else
                cmd->verb = value;
            continue;
        }
        first = 0;
        if (s_add_param (self, &n, name, value, group) != 0)
            return err_fail (err, err_len, "%s:%d: out of memory", cmd->file, cmd->line);
    }
    cmd->n_params = n;
    cmd->params = self->params;
    return (cmd->verb || cmd->continuation || n > 0) ? 0 : 1;
}

int dss_reader_next (dss_reader_t *self, dss_cmd_t *cmd, char *err, size_t err_len)
{
    while (self->depth > 0) {
        frame_t *fr = &self->stack[self->depth - 1];
        if (fr->pos >= fr->len) {
            free (fr->buf);
            fr->buf = NULL;
            if (fr->restore)
                snprintf (self->cwd, sizeof self->cwd, "%s", fr->saved_cwd);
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
        /* Block comments as OpenDSS reads them: a line starting (in its
         * first column) with slash-star opens one; every line up to and
         * including the one holding star-slash is skipped whole. */
        if (fr->in_block) {
            if (strstr (s, "*/"))
                fr->in_block = 0;
            continue;
        }
        if (s[0] == '/' && s[1] == '*') {
            fr->in_block = strstr (s + 2, "*/") == NULL;
            continue;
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
