/* fileset.h: the files of one run written as a set.  An output folder is
 * locked for the writing (an advisory flock on the folder itself: a second
 * run waits, and a process that dies lets go); every file is first written
 * to a temporary in the folder of its destination; only when all are
 * written are they renamed into place, the files they replace kept aside
 * until every rename has succeeded, so that a failure puts the earlier set
 * back and removes every new file.  SIGINT, SIGTERM and SIGHUP remove the
 * temporaries before the process ends; temporaries left by processes that
 * died anyway (SIGKILL) are removed by the next run into the folder.
 * Temporaries are named ".flange-PID-N.tmp", whatever their destination.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_FILESET_H
#define FLANGE_FILESET_H

#include <stddef.h>
#include <stdio.h>

typedef struct FsFile FsFile;
typedef struct FileSet {
    char   *dir;
    int     lock_fd;           /* the folder, flocked; -1 when not locked */
    FsFile *f;
    int     n, cap;
} FileSet;

/* Lock dir (created if need be) for a set of files.  When another process
 * holds it, say so on stderr unless quiet, and wait.  Sweeps the stale
 * temporaries of dead processes from dir and dir/holds.  0, or -1 with err. */
int   fs_begin(FileSet *fs, const char *dir, int quiet, char *err, size_t errlen);
/* A new file of the set, to replace dest: its temporary, created empty in
 * dest's folder (made if need be); the path is the set's.  NULL with err. */
const char *fs_add(FileSet *fs, const char *dest, char *err, size_t errlen);
/* fs_add, and a stream on the temporary; close it with fs_close. */
FILE *fs_open(FileSet *fs, const char *dest, char *err, size_t errlen);
/* Close a stream from fs_open; 0, or -1 with err (about dest) if anything
 * failed to be written. */
int   fs_close(FILE *f, const char *dest, char *err, size_t errlen);
/* Put every file of the set in place, or none: 0, or -1 with err (the
 * earlier files are back and the new ones gone).  Then unlock. */
int   fs_commit(FileSet *fs, char *err, size_t errlen);
/* Remove every temporary of the set and unlock; the folder keeps what it
 * had. */
void  fs_abort(FileSet *fs);

/* Lock dir alone (for `flange holds --drop`, `--clear`): the folder's
 * descriptor, or -1 with err; close it to unlock. */
int   fs_lock_dir(const char *dir, int quiet, char *err, size_t errlen);
/* Remove from dir the temporaries of processes that no longer run; how
 * many. */
int   fs_sweep(const char *dir);
/* A fresh temporary name in folder `dir` ("." for "") into buf. */
void  fs_tmp_name(char *buf, size_t n, const char *dir, const char *kind);
/* mkdir -p; 0 or -1 with errno set. */
int   fs_mkdirs(const char *dir);

#endif
