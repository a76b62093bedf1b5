/* fuzz_model.c: libFuzzer harness for the diagram reader and the compiler.
 * The input bytes are a diagram text; it is read with dgm_read_string and, if
 * that succeeds, compiled (model_compile frees the diagram on failure) and
 * freed.  Diagnostics go to an in-memory stream and are discarded.
 * Build and run: tests/fuzz/README.md.
 * SPDX-License-Identifier: MIT */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dgm.h"
#include "model.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* The reader takes a NUL-terminated text; embedded NULs just end it early. */
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';

    char *buf = NULL;
    size_t len = 0;
    DiagList d = { 0 };
    d.out = open_memstream(&buf, &len);
    if (!d.out) {
        free(text);
        return 0;
    }
    Diagram *dg = dgm_read_string(text, "fuzz.json", &d);
    if (dg) {
        Model *m = model_compile(dg, NULL, 0, &d);
        if (m)
            model_free(m);
    }
    fclose(d.out);
    free(buf);
    free(text);
    return 0;
}
