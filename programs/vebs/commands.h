/* The subcommands of vebs: add a line here and a cmd_<name>.c defining `const cli_command cmd_<name>`,
 * its option table, usage texts and run function (cli_options.h). */
#ifndef VEBS_COMMANDS_H
#define VEBS_COMMANDS_H

#include "cli_options.h"

#define VEBS_COMMANDS                                                                               \
    VEBS_COMMAND(info, "print a mesh's counts, components and checks")                            \
    VEBS_COMMAND(transfer, "transfer template blendshapes onto a target with virtual-edge constraints") \
    VEBS_COMMAND(rig, "refine transferred blendshapes to reproduce example poses of the target") \
    VEBS_COMMAND(detect, "find virtual edges (thin double layers) and thin them; write EDGES.txt") \
    VEBS_COMMAND(check, "count self-intersections: total, new vs a reference pose, by part pair")   \
    VEBS_COMMAND(demo, "run the whole pipeline on the embedded demo head (no files needed)")      \
    VEBS_COMMAND(view, "show a GLB's blendshapes in the three.js viewer (serves or writes the page)") \
    VEBS_COMMAND(retarget, "fit a performance in template weights and replay it on a target") \
    VEBS_COMMAND(correspond, "marker correspondence for a target of another topology; write the fit")

#define VEBS_COMMAND(name, summary) extern const cli_command cmd_##name;
VEBS_COMMANDS
#undef VEBS_COMMAND

#endif
