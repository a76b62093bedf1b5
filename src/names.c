/* names.c: open addressing with linear probing over FNV-1a hashes; the table
 * only grows (a compile or a read never removes a name).
 * SPDX-License-Identifier: MIT */
#include "names.h"

#include <stdlib.h>
#include <string.h>

static unsigned hash(const char *s, size_t len)
{
    unsigned h = 2166136261u;
    for (size_t k = 0; k < len; k++)
        h = (h ^ (unsigned char)s[k]) * 16777619u;
    return h;
}

static int slot(const Names *t, const char *key, size_t len)
{
    unsigned mask = (unsigned)t->cap - 1, h = hash(key, len) & mask;
    while (t->key[h] && !(strncmp(t->key[h], key, len) == 0 && t->key[h][len] == 0))
        h = (h + 1) & mask;
    return (int)h;
}

static int grow(Names *t)
{
    if (t->cap > (1 << 29))
        return -1;
    int cap = t->cap ? 2 * t->cap : 64;
    Names g = { calloc((size_t)cap, sizeof *g.key), malloc((size_t)cap * sizeof *g.val), cap, t->n };
    if (!g.key || !g.val) {
        free(g.key);
        free(g.val);
        return -1;
    }
    for (int k = 0; k < t->cap; k++)
        if (t->key[k]) {
            int s = slot(&g, t->key[k], strlen(t->key[k]));
            g.key[s] = t->key[k];
            g.val[s] = t->val[k];
        }
    free(t->key);
    free(t->val);
    *t = g;
    return 0;
}

int names_add(Names *t, const char *key, int val)
{
    size_t len = strlen(key);
    if (t->cap) {
        int s = slot(t, key, len);
        if (t->key[s])
            return t->val[s];
    }
    if (2 * (t->n + 1) > t->cap && grow(t) != 0)
        return -1;
    int s = slot(t, key, len);
    t->key[s] = key;
    t->val[s] = val;
    t->n++;
    return val;
}

int names_get(const Names *t, const char *key, size_t len)
{
    if (!t->cap)
        return -1;
    int s = slot(t, key, len);
    return t->key[s] ? t->val[s] : -1;
}

const char *names_key(const Names *t, const char *key, size_t len)
{
    return t->cap ? t->key[slot(t, key, len)] : NULL;
}

void names_free(Names *t)
{
    free(t->key);
    free(t->val);
    *t = (Names){ 0 };
}
