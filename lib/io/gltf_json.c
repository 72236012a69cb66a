/* The bufferView and accessor objects of glTF's JSON, shared by the export and the rewrite. */
#include "io/gltf_json.h"

static json_t *float_array(const float *v, int count)
{
    json_t *a = json_array();
    for (int c = 0; a && c < count; c++)
        if (json_array_append_new(a, json_real((double)v[c])) != 0) {
            json_decref(a);
            return NULL;
        }
    return a;
}

/* value set under key, or NULL (the object freed) when anything failed. */
static json_t *set_or_free(json_t *o, const char *key, json_t *value)
{
    if (o == NULL || value == NULL || json_object_set_new(o, key, value) != 0) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *vebs__gltf_view_json(uint64_t offset, uint64_t length, int target, uint32_t stride)
{
    json_t *o =
        json_pack("{s:i,s:I,s:I}", "buffer", 0, "byteOffset", (json_int_t)offset, "byteLength", (json_int_t)length);
    if (target)
        o = set_or_free(o, "target", json_integer(target));
    if (stride)
        o = set_or_free(o, "byteStride", json_integer(stride));
    return o;
}

json_t *vebs__gltf_accessor_json(json_int_t view, int component, uint64_t count, const char *type, int normalized,
                                 int bounds, const float *min, const float *max)
{
    json_t *o = json_object();
    if (view >= 0)
        o = set_or_free(o, "bufferView", json_integer(view));
    o = set_or_free(o, "componentType", json_integer(component));
    o = set_or_free(o, "count", json_integer((json_int_t)count));
    o = set_or_free(o, "type", json_string(type));
    if (normalized)
        o = set_or_free(o, "normalized", json_true());
    if (bounds > 0) {
        o = set_or_free(o, "min", float_array(min, bounds));
        o = set_or_free(o, "max", float_array(max, bounds));
    }
    return o;
}
