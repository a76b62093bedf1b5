#!/bin/sh
# mkman.sh FLANGE: the man page flange(1) on stdout, made from the --help
# texts of the flange executable given, so the two never differ.  The
# sections that --help has no room for (exit status, environment, files)
# are written here.
F=${1:-build/flange}
set -e
version=$("$F" --version | sed 's/^flange //')
# roff for preformatted text: backslashes, a leading dot or quote, hyphens
esc() { sed -e 's/\\/\\e/g' -e "s/^\\([.']\\)/\\\\\\&\\1/" -e 's/-/\\-/g'; }
cat <<HEAD
.TH FLANGE 1 "" "flange $version" "User Commands"
.SH NAME
flange \\- block-diagram simulator for electro-mechanical systems
.SH SYNOPSIS
.B flange
.I COMMAND
.RI [ ARGS ]
.SH DESCRIPTION
flange reads a block diagram (JSON) of signal blocks around rotational,
translational and electrical networks, simulates it, and writes every
scope's traces as CSV and a picture of it as PNG.
.PP
.nf
HEAD
"$F" --help | esc
echo ".fi"
echo ".SH COMMANDS"
for c in run check set blocks measure holds; do
    echo ".SS flange $c"
    echo ".nf"
    "$F" "$c" --help | esc
    echo ".fi"
done
cat <<'TAIL'
.SH EXIT STATUS
0 when the command succeeded, 1 for an error of the model, the run or the
data, 2 for a usage error.
.SH ENVIRONMENT
.TP
.B FLANGE_RENDER
the renderer to load instead of
.I libflange-render.so
beside the executable or in
.IR PREFIX /lib/flange/.
.TP
.B FLANGE_FONT
the TrueType font of the pictures instead of
.IR PREFIX /share/flange/DejaVuSans.ttf
or the system's DejaVu Sans.
.SH FILES
.TP
.IR PREFIX /lib/flange/libflange-render.so
the renderer, loaded only when a picture is drawn
.TP
.IR PREFIX /share/flange/DejaVuSans.ttf
the font of the pictures
.TP
.IR DIR /holds/ LABEL .hold
a held run of output folder
.I DIR
.SH SEE ALSO
The diagram format: docs/diagram-format.md in flange's sources.
TAIL
