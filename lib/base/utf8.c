/* RFC 3629's table: the lead byte gives the length and the range of the second byte, which rules out
 * overlong forms, the surrogates D800..DFFF and code points above U+10FFFF; the other bytes are
 * 80..BF. */
#include "base/utf8.h"

size_t vebs__utf8_length(const unsigned char *p, size_t left)
{
    unsigned lead = p[0], lo = 0x80, hi = 0xBF;
    size_t n = lead < 0x80 ? 1 : lead < 0xC2 ? 0 : lead < 0xE0 ? 2 : lead < 0xF0 ? 3 : lead < 0xF5 ? 4 : 0;
    if (lead == 0xE0)
        lo = 0xA0;
    else if (lead == 0xED)
        hi = 0x9F;
    else if (lead == 0xF0)
        lo = 0x90;
    else if (lead == 0xF4)
        hi = 0x8F;
    if (n == 0 || n > left || (n > 1 && (p[1] < lo || p[1] > hi)))
        return 0;
    for (size_t k = 2; k < n; k++)
        if (p[k] < 0x80 || p[k] > 0xBF)
            return 0;
    return n;
}
