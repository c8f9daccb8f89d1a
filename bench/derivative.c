/* Derivative cost: time of forward-mode and reverse-mode renders of the
 * continuous term relative to the primal render at equal spp, on the demo
 * scene and its ~1M-triangle variant, and peak memory (max RSS of a child
 * process doing only that render) at two spp values. Derivative with
 * respect to the knot's vertex positions, tangent translate(1, 0, 0);
 * reverse mode with a unit adjoint, gradients for every parameter.
 * Bars: forward <= 2x, backward <= 3x the primal time; memory independent
 * of spp. These figures are for the continuous term alone; the last column
 * times the full forward derivative (continuous, primary and indirect terms
 * at the same spp each, projective guiding construction included).
 *
 * Options: `bench_derivative --help`. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "bench_util.h"
#include "penumbra/penumbra.h"

typedef enum job { JOB_PRIMAL, JOB_FORWARD, JOB_BACKWARD, JOB_FORWARD_FULL } job;

typedef struct setup {
    pn_context *ctx;
    pn_scene *sc;
    uint32_t param;
    float *tangent, *img, *adjoint;
    float **grads;
    size_t n;
} setup;

static int make_setup(setup *s, const char *scene)
{
    memset(s, 0, sizeof *s);
    if (pn_context_create(0, &s->ctx) != PN_OK) return 1;
    if (pn_scene_load_builtin(s->ctx, scene, &s->sc) != PN_OK) return 1;
    if (pn_scene_param_find(s->sc, "knot.vertex_positions", &s->param) != PN_OK) return 1;
    pn_param_info pi;
    pn_scene_param_info(s->sc, s->param, &pi);
    s->tangent = malloc(sizeof(float) * pi.size);
    for (uint32_t i = 0; i < pi.size; ++i) s->tangent[i] = i % 3 == 0 ? 1.0f : 0.0f;
    pn_scene_info info;
    pn_scene_get_info(s->sc, &info);
    s->n = (size_t)info.width * info.height * 3u;
    s->img = malloc(sizeof(float) * s->n);
    s->adjoint = malloc(sizeof(float) * s->n);
    for (size_t i = 0; i < s->n; ++i) s->adjoint[i] = 1.0f;
    uint32_t np = pn_scene_param_count(s->sc);
    s->grads = calloc(np, sizeof(float *));
    for (uint32_t k = 0; k < np; ++k) {
        pn_scene_param_info(s->sc, k, &pi);
        s->grads[k] = malloc(sizeof(float) * pi.size);
    }
    return 0;
}

static double run_job(setup *s, job j, uint32_t spp)
{
    pn_render_stats st;
    pn_status rc;
    if (j == JOB_PRIMAL) {
        pn_render_options o;
        memset(&o, 0, sizeof o);
        o.spp = spp;
        rc = pn_render(s->ctx, s->sc, &o, s->img);
    } else {
        pn_derivative_options o;
        memset(&o, 0, sizeof o);
        o.spp = spp;
        if (j != JOB_FORWARD_FULL) o.sppp = o.sppi = PN_SPP_OFF; /* the continuous term alone */
        rc = j == JOB_BACKWARD ? pn_render_backward(s->ctx, s->sc, s->adjoint, &o, s->grads)
                               : pn_render_forward(s->ctx, s->sc, s->param, s->tangent, &o, s->img);
    }
    if (rc != PN_OK) {
        fprintf(stderr, "bench_derivative: %s\n", pn_context_message(s->ctx));
        return -1.0;
    }
    pn_context_render_stats(s->ctx, &st);
    return st.seconds;
}

/* Peak RSS (MiB) of a child process that loads the scene and runs one job;
 * the child reports its own getrusage through a pipe. */
static double peak_mib(const char *scene, job j, uint32_t spp)
{
    int fd[2];
    if (pipe(fd) != 0) return -1.0;
    pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        setup s;
        long kb = -1;
        if (make_setup(&s, scene) == 0 && run_job(&s, j, spp) >= 0.0) {
            struct rusage ru;
            getrusage(RUSAGE_SELF, &ru);
            kb = ru.ru_maxrss;
        }
        if (write(fd[1], &kb, sizeof kb) != (ssize_t)sizeof kb) _exit(1);
        _exit(0);
    }
    close(fd[1]);
    long kb = -1;
    if (pid < 0 || read(fd[0], &kb, sizeof kb) != (ssize_t)sizeof kb) kb = -1;
    close(fd[0]);
    int status;
    if (pid > 0) waitpid(pid, &status, 0);
    return kb < 0 ? -1.0 : (double)kb / 1024.0;
}

static double median_time(setup *s, job j, uint32_t spp, int repeat)
{
    double t[16];
    for (int k = 0; k < repeat; ++k) t[k] = run_job(s, j, spp);
    return bench_median(t, (size_t)repeat);
}

static const char USAGE[] =
    "usage: bench_derivative [--spp N] [--repeat R]\n"
    "Forward and reverse continuous-term renders against the primal at equal spp (default 16), peak memory\n"
    "at two spp, and the full forward derivative (all terms, guiding included), on the demo scene and its\n"
    "~1M-triangle variant; medians of R runs (3).\n";

int main(int argc, char **argv)
{
    int a = bench_args(argc, argv, USAGE);
    if (a >= 0) return a;
    uint32_t spp = 16;
    int repeat = 3;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--spp")) spp = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--repeat")) repeat = atoi(argv[i + 1]);
        else return bench_unknown(argv[0], argv[i], USAGE);
    }
    if (repeat < 1) repeat = 1;
    if (repeat > 16) repeat = 16;
    const char *scenes[] = {"demo", "demo-heavy"};
    printf("bench_derivative: %u spp, median of %d runs; forward: d/d knot.vertex_positions along x; backward: all parameters\n",
           spp, repeat);
    printf("%-11s %9s %9s %9s %8s %8s %9s   %s\n", "scene", "primal s", "forward s", "backward s", "fwd/pr", "bwd/pr",
           "full/pr", "peak MiB primal/forward/backward at spp, 4*spp");
    for (int k = 0; k < 2; ++k) {
        setup s;
        if (make_setup(&s, scenes[k])) {
            fprintf(stderr, "bench_derivative: cannot set up %s\n", scenes[k]);
            return 1;
        }
        double tp = median_time(&s, JOB_PRIMAL, spp, repeat);
        double tf = median_time(&s, JOB_FORWARD, spp, repeat);
        double tb = median_time(&s, JOB_BACKWARD, spp, repeat);
        double tfull = median_time(&s, JOB_FORWARD_FULL, spp, 1);
        printf("%-11s %9.3f %9.3f %9.3f %8.2f %8.2f %9.2f  ", scenes[k], tp, tf, tb, tf / tp, tb / tp, tfull / tp);
        for (int j = 0; j < 3; ++j)
            printf(" %.0f/%.0f", peak_mib(scenes[k], (job)j, spp), peak_mib(scenes[k], (job)j, 4 * spp));
        printf("\n");
        fflush(stdout);
    }
    return 0;
}
