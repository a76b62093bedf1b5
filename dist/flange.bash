# bash completion for flange.  Commands and options are read from
# `flange --help` and `flange COMMAND --help`, block names from
# `flange blocks`, trace names from a CSV's header and labels from
# `flange holds DIR`, so the completion always matches the program.
# SPDX-License-Identifier: MIT

_flange_commands() {
    "$1" --help 2>/dev/null | awk '/^commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } on && /^$/ { on = 0 }'
}

_flange_options() {
    "$1" "$2" --help 2>/dev/null | grep -oE '(^|[ ,[])--?[a-z][a-z-]*' | sed -E 's/^[ ,[]//' | sort -u
}

_flange_blocks() {
    "$1" blocks 2>/dev/null | awk '/^  [A-Za-z]/ { print $1 }'
}

_flange() {
    local prog=${1:-flange} cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]}
    local cmd=${COMP_WORDS[1]} IFS=$'\n'
    COMPREPLY=()
    if [ "$COMP_CWORD" -eq 1 ]; then
        COMPREPLY=($(compgen -W "$(_flange_commands "$prog"; printf '%s\n' help --help --version)" -- "$cur"))
        return
    fi
    case $prev in
        -o|--out) COMPREPLY=($(compgen -d -- "$cur")); return ;;
        --set|--hold|--stop|--size|--from|--to|--cursor|--max-rows|--at|--amp|--cross|--drop)
            if [ "$cmd" = holds ] && [ "$prev" = --drop ]; then
                local dir=${COMP_WORDS[2]}
                COMPREPLY=($(compgen -W "$("$prog" holds "$dir" -q 2>/dev/null | awk '/^[^ ].*\(created / { sub(/   \(created .*/, ""); print }')" -- "$cur"))
            fi
            return ;;
    esac
    if [[ $cur == -* ]]; then
        COMPREPLY=($(compgen -W "$(_flange_options "$prog" "$cmd")" -- "$cur"))
        return
    fi
    # the positional arguments: the first one after the command and what follows it
    local k n=0
    for ((k = 2; k < COMP_CWORD; k++)); do
        case ${COMP_WORDS[k]} in
            -o|--out|--set|--hold|--stop|--size|--from|--to|--cursor|--max-rows|--at|--amp|--cross|--drop) ((k++)) ;;
            -*) ;;
            *) ((n++)) ;;
        esac
    done
    case $cmd in
        run|check|set)
            [ $n = 0 ] && COMPREPLY=($(compgen -f -X '!*.json' -- "$cur") $(compgen -d -- "$cur")) ;;
        blocks)
            [ $n = 0 ] && COMPREPLY=($(compgen -W "$(_flange_blocks "$prog")" -- "$cur")) ;;
        measure)
            if [ $n = 0 ]; then
                COMPREPLY=($(compgen -f -X '!*.csv' -- "$cur") $(compgen -d -- "$cur"))
            elif [ $n = 1 ]; then
                local csv=${COMP_WORDS[2]}
                [ -f "$csv" ] && COMPREPLY=($(compgen -W "$(head -n 1 -- "$csv" | tr -d '\r' | tr ',' '\n' | tail -n +2 | sed 's/^"//; s/"$//')" -- "$cur"))
            fi ;;
        holds)
            [ $n = 0 ] && COMPREPLY=($(compgen -d -- "$cur")) ;;
    esac
}

complete -o filenames -F _flange flange
