/* dgm.h: the diagram file (JSON, format v1, docs/diagram-format.md): reading
 * into a Diagram, and rewriting a file in place for `flange set`.
 * The reader checks syntax and structure (keys, types, names); it does not
 * evaluate parameters (compile.c does, with the block's ParamSpec kinds).
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_DGM_H
#define FLANGE_DGM_H

#include <jansson.h>

#include "diag.h"
#include "names.h"

/* Limits that keep any input within bounded time and memory: subsystems
 * nested deeper than this are an error (a file that includes itself under
 * another path would otherwise recurse until the stack overflows) ... */
#define DGM_MAX_DEPTH   100
/* ... and so is a model that flattens to more blocks than this (files that
 * each include the level below twice grow exponentially). */
#define DGM_MAX_BLOCKS  2000000
/* Start and stop times are within +-DGM_MAX_TIME seconds (a double still
 * resolves an eighth of a second there). */
#define DGM_MAX_TIME    1e15

typedef struct DgLoc { int line, col; } DgLoc;    /* 1-based; 0 = unknown */

typedef struct DgParam {
    char   *name;
    json_t *value;        /* a reference of its own: number, string, bool, array, null */
    DgLoc   loc;          /* position of the value */
} DgParam;

typedef struct Diagram Diagram;

typedef struct DgBlock {
    char    *type, *name;
    int      index;       /* position in blocks[] */
    DgLoc    loc;         /* position of the block object */
    DgParam *params;  int n_params;   /* every key except type/name/(subsystem keys) */
    Diagram *sub;         /* type "Subsystem": its contents (inline or from "file") */
    char    *sub_file;    /* the "file" key as written, or NULL when inline */
} DgBlock;

typedef struct DgSignal {
    char  *from;          /* "Block" or "Block.port" */
    char **to;  int n_to; /* "to" may be one string or an array */
    int    index;
    DgLoc  loc;
} DgSignal;

typedef struct DgNode {
    char **ports; int n;  /* "Block.port" or "Block" */
    int    index;
    DgLoc  loc;
} DgNode;

typedef struct DgSim {                /* NAN / NULL when not given */
    double start, stop, reltol, abstol, max_step, init_step;
    char  *solver;                    /* "dopri" | "bdf" */
    DgLoc  loc_solver;
} DgSim;

struct Diagram {
    char     *file;       /* path as opened (relative paths resolved against the includer) */
    char     *text;       /* file contents, NUL-terminated; NULL for an inline subsystem */
    json_t   *root;       /* the parsed file while it is read; NULL after */
    char     *name;       /* "name", default: file stem */
    char     *init_text;  /* script text: inline, or the contents of the .m file */
    char     *init_file;  /* path of the .m file (resolved), NULL if inline or none */
    DgLoc     init_loc;
    DgSim     sim;
    DgParam  *vars;   int n_vars;     /* "variables": { NAME: value } */
    DgParam  *mask;   int n_mask;     /* subsystem mask parameters: { NAME: default } */
    DgBlock  *blocks; int n_blocks;
    DgSignal *signals; int n_signals;
    DgNode   *nodes;  int n_nodes;
    Diagram  *parent; /* the diagram that first included it, NULL at the top */
    /* derived by the reader */
    Names     names;  /* block name -> index in blocks[] */
    int       n_term[3], term0[3];     /* DG_INPORT..DG_PORT blocks: count, first */
    long      n_flat; /* blocks once subsystems are expanded (at most DGM_MAX_BLOCKS + 1) */
    int       refs;   /* a subsystem file is read once and shared by its instances */
};

enum { DG_INPORT, DG_OUTPORT, DG_PORT };   /* Diagram.n_term, term0 */

/* Read a diagram file and, recursively, the subsystem files it references.
 * Every problem is reported to d; returns NULL if any error was found. */
Diagram *dgm_read(const char *path, DiagList *d);
/* Read from a string (tests); `name` is used as the file name in messages. */
Diagram *dgm_read_string(const char *text, const char *name, DiagList *d);
void     dgm_free(Diagram *g);
/* The block of g whose name is the first len bytes of name, or NULL. */
const DgBlock *dgm_block(const Diagram *g, const char *name, size_t len);

/* `flange set`: apply assignments "Block/Path.param=EXPR" or "NAME=EXPR"
 * (a model variable, kept in "variables") to the file at path, changing only
 * the bytes of the values concerned (or inserting one line for a new key),
 * check that the model has no errors it did not have before (read and
 * compiled as `flange check` does), and replace the file atomically with
 * one of the same mode and owner, under an exclusive lock on the file (two
 * sets take turns).  A read-only file is refused unless force.  Returns 0
 * or -1 after reporting to d; on error the file is untouched. */
int dgm_set(const char *path, int n, char *const *assign, int force, DiagList *d);

/* The text of g's file (a top-level diagram) with the assignments applied,
 * as dgm_set writes it but neither checked nor written; NULL after
 * reporting to d. */
char *dgm_edit_text(const Diagram *g, int n, char *const *assign, DiagList *d);

/* name made safe as one component of a path (the default output folder
 * out/<name>): '/', '\' and control characters as '_', no leading '.', at
 * most n - 1 bytes (cut at a character boundary), never empty. */
void dgm_safe_name(const char *name, char *buf, size_t n);

/* rel resolved against the directory of base (a file path); malloc'ed.
 * Every path written in a diagram (init scripts, subsystem files, data
 * files of blocks) is resolved this way. */
char *dgm_path_rel(const char *base, const char *rel);

/*---- positions (dgm_read.c), shared with dgm_edit.c ----*/

/* jansson gives no positions of values, so a second pass over the text
 * records them.  Columns count UTF-8 characters, as jansson's do. */
typedef struct DgTok DgTok;
typedef struct DgMember {
    char    *key;         /* unescaped */
    unsigned key_start;   /* byte offset of the key's opening quote */
    DgLoc    key_loc;
} DgMember;
struct DgTok {
    unsigned  start, end; /* the value's bytes: text[start, end) (texts < 2 GiB) */
    DgTok    *item;       /* n array items, or the n member values of an object */
    DgMember *mem;        /* objects: the n keys, in text order */
    DgLoc     loc;        /* where the value starts */
    int       n;          /* items or members */
    char      kind;       /* '{' object, '[' array, '"' string, '0' number, 'l' literal */
};
/* The positions of every value in a JSON text; NULL if it is not valid JSON
 * (call after jansson has accepted it). Free with dgm_tok_free. */
DgTok       *dgm_tok_parse(const char *text, size_t len);
void         dgm_tok_free(DgTok *t);
/* The value of member `key` of object t, or NULL; *k gets its index. */
const DgTok *dgm_tok_get(const DgTok *t, const char *key, int *k);

#endif
