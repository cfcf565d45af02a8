/*
 * A small ipgsim planner plugin in C: `c_seek` drives straight at its goal and waits
 * while another agent is close ahead. Build:
 *
 *   cc -shared -fPIC -O2 -I plugins/sdk/include plugins/c_example/c_example.c \
 *      -o libc_example.so -lm
 *
 * Config (JSON object from the scene): {"speed": m/s (default: v_max),
 * "gap": m, free space wanted ahead (default 0.5)}.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ipgsim_plugin.h"

/* The planner type's name; -DC_SEEK_TYPE='"other"' builds a renamed copy (tests use it). */
#ifndef C_SEEK_TYPE
#define C_SEEK_TYPE "c_seek"
#endif

typedef struct {
    double speed; /* <= 0: use v_max */
    double gap;
} Seek;

static char *dup_text(const char *s) {
    size_t n = strlen(s) + 1;
    char *p = malloc(n);
    if (p) memcpy(p, s, n);
    return p;
}

/* Reads the number after "key": in a flat JSON object; 1 if found, -1 if malformed. */
static int number_field(const char *json, const char *key, double *out) {
    char pattern[64];
    snprintf(pattern, sizeof pattern, "\"%s\"", key);
    const char *at = strstr(json, pattern);
    if (!at) return 0;
    at = strchr(at + strlen(pattern), ':');
    if (!at) return -1;
    char *end = NULL;
    double v = strtod(at + 1, &end);
    if (end == at + 1) return -1;
    *out = v;
    return 1;
}

static char *manifest(void) {
    return dup_text(
        "{\"name\": \"c_example\", \"version\": \"0.1.0\", \"planners\": [{"
        "\"type\": \"" C_SEEK_TYPE "\","
        "\"description\": \"C example: straight at the goal, waits while someone is close ahead\","
        "\"config_schema\": {\"type\": \"object\", \"properties\": {"
        "\"speed\": {\"type\": \"number\", \"exclusiveMinimum\": 0, \"description\": \"m/s, default v_max\"},"
        "\"gap\": {\"type\": \"number\", \"minimum\": 0, \"default\": 0.5, \"description\": \"m of free space wanted ahead\"}"
        "}, \"additionalProperties\": false}}]}");
}

static void *create(const char *type_name, const char *config_json, char **error_out) {
    if (strcmp(type_name, C_SEEK_TYPE) != 0) {
        *error_out = dup_text("c_example has no such planner type");
        return NULL;
    }
    Seek s = {0.0, 0.5};
    int r = number_field(config_json, "speed", &s.speed);
    if (r < 0 || (r > 0 && !(s.speed > 0.0))) {
        *error_out = dup_text("speed must be a number > 0");
        return NULL;
    }
    r = number_field(config_json, "gap", &s.gap);
    if (r < 0 || !(s.gap >= 0.0)) {
        *error_out = dup_text("gap must be a number >= 0");
        return NULL;
    }
    Seek *h = malloc(sizeof *h);
    if (!h) {
        *error_out = dup_text("out of memory");
        return NULL;
    }
    *h = s;
    return h;
}

static double wrap(double a) {
    while (a > M_PI) a -= 2.0 * M_PI;
    while (a < -M_PI) a += 2.0 * M_PI;
    return a;
}

static char *plan(void *handle, const IpgsimObservation *o, IpgsimPlanOutput *out) {
    const Seek *s = handle;
    double dx = o->goal.x - o->ego.x, dy = o->goal.y - o->ego.y;
    double dist = sqrt(dx * dx + dy * dy);
    double speed = s->speed > 0.0 ? s->speed : o->limits.v_max;
    /* Arrive: no faster than a stop within the remaining distance allows. */
    double arrive = sqrt(2.0 * 0.5 * o->limits.a_max * (dist > 0.0 ? dist : 0.0));
    if (arrive < speed) speed = arrive;
    double hx = cos(o->ego.theta), hy = sin(o->ego.theta);
    for (size_t i = 0; i < o->others_len; i++) {
        const IpgsimObservedAgent *a = &o->others[i];
        double rx = a->state.x - o->ego.x, ry = a->state.y - o->ego.y;
        double ahead = rx * hx + ry * hy;
        double side = fabs(-rx * hy + ry * hx);
        double clear = ahead - o->radius - a->radius;
        /* Stop while the gap ahead is less than wanted plus the braking distance. */
        double v = o->ego.v > 0.0 ? o->ego.v : 0.0;
        double brake = v * v / (2.0 * o->limits.a_max) + v * o->dt;
        if (ahead > 0.0 && side < o->radius + a->radius + 0.1 && clear < s->gap + brake)
            speed = 0.0;
    }
    double err = dist > 1e-9 ? wrap(atan2(dy, dx) - o->ego.theta) : 0.0;
    if (o->dynamics == IPGSIM_DYNAMICS_HOLONOMIC) {
        out->control.kind = IPGSIM_CONTROL_VELOCITY;
        out->control.vx = dist > 1e-9 ? speed * dx / dist : 0.0;
        out->control.vy = dist > 1e-9 ? speed * dy / dist : 0.0;
    } else {
        double target = fabs(err) < 0.5 ? speed * cos(err) : 0.0;
        out->control.kind = IPGSIM_CONTROL_UNICYCLE;
        out->control.a = (target - o->ego.v) / o->dt;
        out->control.w = 2.0 * err;
    }
    out->trajectory_len = 0;
    return NULL;
}

static void destroy(void *handle) { free(handle); }
static void free_string(char *text) { free(text); }

static const IpgsimPluginVtable VTABLE = {
    IPGSIM_PLUGIN_ABI_VERSION, 0, IPGSIM_LAYOUT, "c_example", "0.1.0",
    manifest, create, plan, destroy, free_string,
};

uint32_t ipgsim_plugin_abi_version(void) { return IPGSIM_PLUGIN_ABI_VERSION; }
const IpgsimPluginVtable *ipgsim_plugin_vtable(void) { return &VTABLE; }
