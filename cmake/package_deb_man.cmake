# SPDX-License-Identifier: Apache-2.0
# Man pages from the programs' own --help, with help2man (target gk_man, cmake/package_deb.cmake):
#
#   cmake -DHELP2MAN=<help2man> -DGZIP=<gzip> -DPROGRAMS=name=path,... -DVERSION=<M.m.p>
#         -DOUT_DIR=<dir> -DWORK_DIR=<scratch> -P package_deb_man.cmake
#
# Writes OUT_DIR/NAME.1.gz for each program, and for `glovekit` one glovekit-COMMAND.1.gz per
# subcommand its --help lists (and per sub-subcommand, e.g. glovekit-firmware-update), found by
# reading that help text, so a new command gets its page without an edit here. Each program runs
# by its bare name from a PATH directory of links, so the pages say `glovekit sim`, never a build
# path. The NAME line is the first line of the program's help text.
cmake_minimum_required(VERSION 3.25)

foreach(var HELP2MAN GZIP PROGRAMS VERSION OUT_DIR WORK_DIR)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "package_deb_man.cmake: ${var} not set")
  endif()
endforeach()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR}/bin)
file(GLOB _old ${OUT_DIR}/*.1.gz)
if(_old)
  file(REMOVE ${_old})
endif()
set(ENV{PATH} "${WORK_DIR}/bin:$ENV{PATH}")
# A fixed locale and width: the same text in every build.
set(ENV{LC_ALL} C.UTF-8)
set(ENV{COLUMNS} 80)

function(help_text command out_var)
  execute_process(COMMAND ${command} --help RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    list(JOIN command " " cmd)
    message(FATAL_ERROR "package_deb_man.cmake: `${cmd} --help` failed (${rc}):\n${out}${err}")
  endif()
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()

# The one-line description for the NAME section: the help text's first line without a leading
# "program: " and a final full stop.
function(whatis text program out_var)
  string(REGEX MATCH "^[^\n]*" line "${text}")
  string(REGEX REPLACE "^${program}: *" "" line "${line}")
  string(REGEX REPLACE "\\.$" "" line "${line}")
  if(line STREQUAL "" OR line MATCHES "^Usage:")
    message(FATAL_ERROR "package_deb_man.cmake: the help of ${program} has no description line")
  endif()
  set(${out_var} "${line}" PARENT_SCOPE)
endfunction()

# The subcommands a CLI11 help text lists: the lines "  NAME   description" under "Subcommands:".
function(subcommands text out_var)
  set(names "")
  string(FIND "${text}" "\nSubcommands:\n" at)
  if(NOT at EQUAL -1)
    string(SUBSTRING "${text}" ${at} -1 tail)
    string(REPLACE "\n" ";" lines "${tail}")
    foreach(l IN LISTS lines)
      if(l MATCHES "^  ([a-z][a-z0-9_-]*)( |$)")
        list(APPEND names ${CMAKE_MATCH_1})
      endif()
    endforeach()
  endif()
  set(${out_var} "${names}" PARENT_SCOPE)
endfunction()

set(pages "")
# page: the man page name; command: the argument list that runs it by its bare name.
function(make_page page command program see_also)
  help_text("${command}" text)
  whatis("${text}" "${program}" name)
  set(runner ${WORK_DIR}/bin/${page})
  if(NOT page STREQUAL program)
    list(JOIN command " " cmd)
    file(WRITE ${runner} "#!/bin/sh\nexec ${cmd} \"$@\"\n")
    file(CHMOD ${runner} PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
         GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endif()
  set(include ${WORK_DIR}/${page}.h2m)
  set(refs "")
  foreach(other IN LISTS see_also)
    list(APPEND refs ".BR ${other} (1)")
  endforeach()
  list(JOIN refs ",\n" refs)
  file(WRITE ${include} "[SEE ALSO]\n${refs}\n.PP\nThe guides in /usr/share/doc/glovekit/ "
                        "(package glovekit-doc), docs/cli.md first.\n")
  execute_process(COMMAND ${HELP2MAN} --no-info --no-discard-stderr --section=1
                          --version-string=${VERSION} --source=GloveKit
                          "--name=${name}" --include=${include}
                          --output=${WORK_DIR}/${page}.1 ${page}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "package_deb_man.cmake: help2man ${page} failed (${rc}):\n${out}${err}")
  endif()
  execute_process(COMMAND ${GZIP} -9nf ${WORK_DIR}/${page}.1 RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "package_deb_man.cmake: gzip ${page}.1 failed (${rc})")
  endif()
  file(COPY ${WORK_DIR}/${page}.1.gz DESTINATION ${OUT_DIR})
  set(pages ${pages} ${page} PARENT_SCOPE)
endfunction()

string(REPLACE "," ";" PROGRAMS "${PROGRAMS}")
foreach(pair IN LISTS PROGRAMS)
  string(REGEX MATCH "^([^=]+)=(.+)$" _ "${pair}")
  set(program ${CMAKE_MATCH_1})
  file(CREATE_LINK ${CMAKE_MATCH_2} ${WORK_DIR}/bin/${program} SYMBOLIC)
endforeach()

foreach(pair IN LISTS PROGRAMS)
  string(REGEX MATCH "^([^=]+)=" _ "${pair}")
  set(program ${CMAKE_MATCH_1})
  help_text(${program} top)
  subcommands("${top}" commands)
  set(command_pages "")
  foreach(c IN LISTS commands)
    list(APPEND command_pages ${program}-${c})
  endforeach()
  make_page(${program} ${program} ${program} "${command_pages}")
  foreach(c IN LISTS commands)
    help_text("${program};${c}" text)
    subcommands("${text}" nested)
    set(nested_pages "")
    foreach(n IN LISTS nested)
      list(APPEND nested_pages ${program}-${c}-${n})
    endforeach()
    make_page(${program}-${c} "${program};${c}" ${program} "${program};${nested_pages}")
    foreach(n IN LISTS nested)
      make_page(${program}-${c}-${n} "${program};${c};${n}" ${program}
                "${program};${program}-${c}")
    endforeach()
  endforeach()
endforeach()
list(LENGTH pages n)
message(STATUS "package_deb_man.cmake: ${n} man pages in ${OUT_DIR}")
