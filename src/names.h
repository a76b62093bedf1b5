/* names.h: a table from names to small non-negative integers (block names
 * to indices, block paths to flattened blocks, ports to nodes), hashed so
 * that reading and compiling stay linear in the size of the model.  Keys are
 * borrowed: they must outlive the table.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_NAMES_H
#define FLANGE_NAMES_H

#include <stddef.h>

typedef struct Names {
    const char **key;
    int         *val;
    int          cap, n;     /* cap: 0 or a power of two */
} Names;

/* key -> val unless key is there already.  Returns val, the value stored
 * before for key, or -1 when out of memory (the table is unchanged). */
int  names_add(Names *t, const char *key, int val);
/* The value of the first len bytes of key (a name inside a longer text, as
 * the block of "Block.port"), or -1. */
int  names_get(const Names *t, const char *key, size_t len);
/* The stored key equal to the first len bytes of key, or NULL (interning). */
const char *names_key(const Names *t, const char *key, size_t len);
void names_free(Names *t);

#endif
