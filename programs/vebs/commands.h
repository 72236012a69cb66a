/* The subcommands of vebs: add a line here and a cmd_<name>.c defining int cmd_<name>(int, char **). */
#ifndef VEBS_COMMANDS_H
#define VEBS_COMMANDS_H

/* Each subcommand: argv[0] is the subcommand's name. Returns the process exit code. */
typedef int (*cli_command_fn)(int argc, char **argv);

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

#define VEBS_COMMAND(name, summary) int cmd_##name(int argc, char **argv);
VEBS_COMMANDS
#undef VEBS_COMMAND

#endif
