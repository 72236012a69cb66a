#include "cli_shared_options.h"

#include <string.h>

void cli_detection_defaults(cli_detection_options *o)
{
    memset(o, 0, sizeof *o);
    o->tau_f = 2, o->per_vertex = 3;
}
