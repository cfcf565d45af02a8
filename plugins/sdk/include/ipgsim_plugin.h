/*
 * ipgsim planner plugins: the C ABI (version 1).
 *
 * A plugin is a shared library exporting two functions:
 *
 *   uint32_t ipgsim_plugin_abi_version(void);            must return IPGSIM_PLUGIN_ABI_VERSION
 *   const IpgsimPluginVtable *ipgsim_plugin_vtable(void); valid for the life of the process
 *
 * Strings the plugin returns (manifest, errors) are released by the host with the
 * vtable's free_string. The manifest is JSON:
 *
 *   {"name": "...", "version": "...",
 *    "planners": [{"type": "NAME", "description": "...", "config_schema": {...}}]}
 *
 * create() receives the planner's config from the scene as a JSON object (without
 * "type"). plan() may be called on different handles from different threads at once,
 * but one handle is never used by two threads at the same time.
 *
 * Plugins are trusted native code: the host cannot protect itself from a crash here.
 * Mirrors plugins/sdk/src/lib.rs; the sizes below are checked by both sides.
 */
#ifndef IPGSIM_PLUGIN_H
#define IPGSIM_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define IPGSIM_PLUGIN_ABI_VERSION 1u

#define IPGSIM_DYNAMICS_UNICYCLE 0u  /* state (x, y, theta, v), control (a, w) */
#define IPGSIM_DYNAMICS_HOLONOMIC 1u /* control is the new velocity (vx, vy) */
#define IPGSIM_CONTROL_UNICYCLE 0u
#define IPGSIM_CONTROL_VELOCITY 1u

typedef struct IpgsimAgentState {
    double x, y;   /* m */
    double theta;  /* rad */
    double v;      /* signed forward speed, m/s */
} IpgsimAgentState;

typedef struct IpgsimGoal {
    double x, y;              /* m */
    double tolerance;         /* m */
    double heading;           /* rad, only if has_heading */
    double heading_tolerance; /* rad */
    uint32_t has_heading;
    uint32_t reserved;
} IpgsimGoal;

typedef struct IpgsimLimits {
    double v_min, v_max; /* m/s */
    double a_max;        /* m/s^2 */
    double w_max;        /* rad/s */
} IpgsimLimits;

typedef struct IpgsimObservedAgent {
    uint64_t id;
    IpgsimAgentState state;
    double vx, vy;           /* m/s */
    double radius;           /* m */
    double goal_x, goal_y;   /* the ego's estimate, m */
    uint32_t is_static;      /* nonzero: stopped for good */
    uint32_t reserved;
} IpgsimObservedAgent;

typedef struct IpgsimObstaclePoint {
    double x, y;     /* nearest point on the surface, m */
    double distance; /* signed distance from the ego's centre, m */
} IpgsimObstaclePoint;

typedef struct IpgsimObservation {
    uint64_t step;
    double time; /* s */
    double dt;   /* s */
    uint64_t ego_id;
    IpgsimAgentState ego;
    double ego_vx, ego_vy; /* m/s */
    double radius;         /* m */
    uint32_t dynamics;     /* IPGSIM_DYNAMICS_* */
    uint32_t reserved;
    IpgsimGoal goal;
    IpgsimLimits limits;
    const IpgsimObservedAgent *others; /* nearest first */
    size_t others_len;
    const IpgsimObstaclePoint *obstacles; /* obstacles, then boundary sides; nearest first */
    size_t obstacles_len;
} IpgsimObservation;

typedef struct IpgsimControl {
    uint32_t kind; /* IPGSIM_CONTROL_* */
    uint32_t reserved;
    double a, w;   /* unicycle: m/s^2, rad/s */
    double vx, vy; /* velocity: m/s */
} IpgsimControl;

typedef struct IpgsimPlanOutput {
    IpgsimControl control;
    IpgsimAgentState *trajectory; /* host-owned buffer, optional to fill */
    size_t trajectory_capacity;
    size_t trajectory_len; /* set by the plugin, at most the capacity */
} IpgsimPlanOutput;

typedef struct IpgsimLayout {
    uint32_t observation, agent_state, goal, limits;
    uint32_t observed_agent, obstacle_point, control, plan_output;
} IpgsimLayout;

typedef struct IpgsimPluginVtable {
    uint32_t abi_version; /* IPGSIM_PLUGIN_ABI_VERSION */
    uint32_t reserved;
    IpgsimLayout layout;  /* IPGSIM_LAYOUT */
    const char *name;     /* static, UTF-8 */
    const char *version;  /* static, UTF-8 */
    char *(*manifest)(void);
    /* A handle, or NULL with *error_out set. */
    void *(*create)(const char *type_name, const char *config_json, char **error_out);
    /* NULL on success, else error text. */
    char *(*plan)(void *handle, const IpgsimObservation *observation, IpgsimPlanOutput *output);
    void (*destroy)(void *handle);
    void (*free_string)(char *text);
} IpgsimPluginVtable;

#define IPGSIM_LAYOUT                                                                   \
    {                                                                                   \
        (uint32_t)sizeof(IpgsimObservation), (uint32_t)sizeof(IpgsimAgentState),        \
            (uint32_t)sizeof(IpgsimGoal), (uint32_t)sizeof(IpgsimLimits),               \
            (uint32_t)sizeof(IpgsimObservedAgent), (uint32_t)sizeof(IpgsimObstaclePoint), \
            (uint32_t)sizeof(IpgsimControl), (uint32_t)sizeof(IpgsimPlanOutput)         \
    }

#if UINTPTR_MAX == 0xffffffffffffffffu
_Static_assert(sizeof(IpgsimAgentState) == 32, "IpgsimAgentState size");
_Static_assert(sizeof(IpgsimGoal) == 48, "IpgsimGoal size");
_Static_assert(sizeof(IpgsimLimits) == 32, "IpgsimLimits size");
_Static_assert(sizeof(IpgsimObservedAgent) == 88, "IpgsimObservedAgent size");
_Static_assert(sizeof(IpgsimObstaclePoint) == 24, "IpgsimObstaclePoint size");
_Static_assert(sizeof(IpgsimObservation) == 208, "IpgsimObservation size");
_Static_assert(sizeof(IpgsimControl) == 40, "IpgsimControl size");
_Static_assert(sizeof(IpgsimPlanOutput) == 64, "IpgsimPlanOutput size");
_Static_assert(sizeof(IpgsimPluginVtable) == 96, "IpgsimPluginVtable size");
#endif

#ifdef __cplusplus
}
#endif

#endif /* IPGSIM_PLUGIN_H */
