/* One frame over MPI ranks (mpirun, loopback only): -n 1, 2 and 3 give the
 * single-process render's file bit for bit (every channel, every header
 * attribute but the time), with casters and split layers, with adaptive
 * sampling, for a farm part and for bdpt; SIGINT to a 3-rank mpirun leaves a
 * valid image and a checkpoint whose resume with 2 ranks completes it bit for
 * bit; SIGTERM to every rank makes mpirun exit 143, and the bdpt resume is
 * bit-identical with the rays of all ranks counted; a rank killed mid-render
 * fails the job (no hang) with rank 0's message naming it, and the checkpoint
 * stays usable; a run without mpirun says nothing about MPI. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "check_workdir.h"
#include "io/exr.h"

static char dir[256];
static const char *binary;
static char scene[1024];
static bool quick;

/* Root in CI, 2 cores, no network: run as root, oversubscribe, loopback and
 * shared memory only. */
#define MPIRUN                                                                                     \
    "mpirun --allow-run-as-root --oversubscribe --mca btl self,vader "                             \
    "--mca btl_vader_single_copy_mechanism none --mca oob_tcp_if_include lo --mca pml ob1 "

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Leak reports off: Open MPI's own allocations are never freed. */
static int sh(const char *line, char *err, size_t n)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "ASAN_OPTIONS=detect_leaks=0 %s", line);
    return workdir_sh(dir, cmd, err, n);
}
static bool load(const char *name, exr_image *img)
{
    return workdir_load(dir, name, img);
}
static bool identical(const char *a, const char *b)
{
    return workdir_identical(dir, a, b);
}
static bool exists(const char *name)
{
    return workdir_exists(dir, name);
}

#define COMMON "--seed 5 --width 48 --threads 1 --quiet --no-preview"
#define LAYERS "--split-lights --split-direct --scattered"

static void render_both(const char *flags, const char *name, int ranks[], int nranks)
{
    char err[8192], line[4096];
    snprintf(line, sizeof line, "%s render %s %s %s -o %s.exr", binary, scene, flags, COMMON, name);
    CHECK(sh(line, err, sizeof err) == 0);
    for (int k = 0; k < nranks; k++) {
        char out[256];
        snprintf(out, sizeof out, "%s_n%d.exr", name, ranks[k]);
        snprintf(line, sizeof line, MPIRUN "-n %d %s render %s %s %s -o %s", ranks[k], binary,
                 scene, flags, COMMON, out);
        int rc = sh(line, err, sizeof err);
        CHECK(rc == 0);
        if (rc != 0)
            fprintf(stderr, "%s\n", err);
        char ref[256];
        snprintf(ref, sizeof ref, "%s.exr", name);
        CHECK(identical(ref, out));
    }
}

static void test_identical(void)
{
    int all[] = {1, 2, 3}, three[] = {3};
    render_both("--spp 8 " LAYERS, "layers", all, 3);
    render_both("--target-noise 0.1 --min-spp 4 --max-spp 32", "adaptive", three, 1);
    render_both("--spp 8 --part 2/3 " LAYERS, "part", three, 1);
    /* bdpt: light-tracing splats land anywhere; every rank's are summed at rank 0 (the main
     * and Scattered layers' splat sums). */
    render_both("--spp 8 --integrator bdpt --split-lights --split-direct --scattered", "bdpt", all,
                3);
    render_both("--spp 8 --integrator bdpt --plain --part 1/3", "bdpt_part", three, 1);
}

/* The pid of rank r among mpirun's children, or -1. */
static pid_t rank_pid(pid_t mpirun, int r)
{
    DIR *d = opendir("/proc");
    pid_t found = -1;
    char want[64];
    snprintf(want, sizeof want, "OMPI_COMM_WORLD_RANK=%d", r);
    for (struct dirent *e; d && found < 0 && (e = readdir(d));) {
        pid_t pid = (pid_t)atoi(e->d_name);
        if (pid <= 0)
            continue;
        char p[64], buf[65536];
        snprintf(p, sizeof p, "/proc/%d/stat", (int)pid);
        FILE *f = fopen(p, "r");
        int ppid = -1;
        if (f) {
            if (fscanf(f, "%*d %*s %*c %d", &ppid) != 1)
                ppid = -1;
            fclose(f);
        }
        if (ppid != mpirun)
            continue;
        snprintf(p, sizeof p, "/proc/%d/environ", (int)pid);
        int fd = open(p, O_RDONLY);
        ssize_t n = fd >= 0 ? read(fd, buf, sizeof buf - 1) : -1;
        if (fd >= 0)
            close(fd);
        for (ssize_t i = 0; i < n; i += (ssize_t)strlen(buf + i) + 1) {
            buf[n] = '\0';
            if (strcmp(buf + i, want) == 0)
                found = pid;
        }
    }
    if (d)
        closedir(d);
    return found;
}

/* Starts mpirun -n ranks with the render's arguments (a shell line) in dir, with extra
 * mpirun options `mca` ("" for none). */
/* With rank_files, each rank's stderr goes straight to rank<R>.txt in dir:
 * what mpirun forwards from a rank can be lost when it tears the job down
 * (seen on a loaded machine), a file cannot. */
static pid_t start_mpirun(int ranks, const char *mca, const char *args, bool rank_files)
{
    pid_t pid = fork();
    if (pid == 0) {
        char line[8192], prog[2048];
        if (rank_files)
            snprintf(prog, sizeof prog,
                     "sh -c 'exec \"$0\" \"$@\" 2>rank$OMPI_COMM_WORLD_RANK.txt' %s", binary);
        else
            snprintf(prog, sizeof prog, "%s", binary);
        snprintf(line, sizeof line,
                 "cd %s && ASAN_OPTIONS=detect_leaks=0 exec " MPIRUN
                 "%s -n %d %s %s 2>%s/mpirun_stderr.txt >/dev/null",
                 dir, mca, ranks, prog, args, dir);
        execl("/bin/sh", "sh", "-c", line, (char *)NULL);
        _exit(127);
    }
    return pid;
}

static int wait_exit(pid_t pid)
{
    int st;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
        ;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Long enough (seconds, at the spp of the tests below) that the signal comes well before the
 * end even on an idle machine. */
#define LONG "--seed 5 --width 64 --threads 1 --quiet --no-preview --split-lights"

static void test_interrupt_resume(void)
{
    char err[8192], line[4096], args[4096];
    const char *spp = quick ? "1024" : "4096";
    snprintf(line, sizeof line, "%s render %s --spp %s %s -o full.exr", binary, scene, spp, LONG);
    CHECK(sh(line, err, sizeof err) == 0);

    snprintf(args, sizeof args,
             "render %s --spp %s %s -o cut.exr --checkpoint ck.bin --checkpoint-every 0", scene,
             spp, LONG);
    pid_t pid = start_mpirun(3, "", args, false);
    CHECK(pid > 0);
    for (int i = 0; i < 60000 && !exists("ck.bin"); i++)
        sleep_ms(1);
    CHECK(exists("ck.bin"));
    /* At once: on an idle machine the frame would otherwise finish first. */
    kill(pid, SIGINT);
    int rc = wait_exit(pid);
    CHECK(rc != 0); /* mpirun reports the job it ended */
    exr_image img;
    memset(&img, 0, sizeof img);
    CHECK(load("cut.exr", &img));
    const char *intr = exr_image_attr(&img, "shadowlayers.interrupted");
    CHECK(intr && strcmp(intr, "1") == 0);
    CHECK(exr_image_channel(&img, "Samples.Y") || exr_image_channel(&img, "Samples"));
    exr_image_free(&img);
    CHECK(!identical("full.exr", "cut.exr"));

    /* Resumed with another rank count: the uninterrupted render. */
    snprintf(line, sizeof line,
             MPIRUN "-n 2 %s render %s --spp %s %s -o resumed.exr --resume ck.bin", binary, scene,
             spp, LONG);
    rc = sh(line, err, sizeof err);
    CHECK(rc == 0);
    if (rc)
        fprintf(stderr, "%s\n", err);
    CHECK(identical("full.exr", "resumed.exr"));
}

/* The "rays" count of a --stats file, or 0. */
static unsigned long long stats_rays(const char *name)
{
    char p[512], text[65536];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "rb");
    size_t len = f ? fread(text, 1, sizeof text - 1, f) : 0;
    text[len] = '\0';
    if (f)
        fclose(f);
    const char *r = strstr(text, "\"rays\": ");
    return r ? strtoull(r + 8, NULL, 10) : 0;
}

/* SIGTERM to every rank (what a batch system's cancel or a signal to the
 * process group does; Open MPI's mpirun itself, signalled, always exits 1):
 * the ranks stop together, rank 0 writes, and all exit 143, so mpirun does.
 * With bdpt, whose splats come from every rank, and --stats: the resume
 * completes the frame bit for bit and counts the rays of the uninterrupted
 * render, so the interrupted run summed every rank's. */
static void test_signal_ranks(void)
{
    char err[8192], line[4096], args[4096];
    const char *opts = quick ? "--spp 256 --integrator bdpt --plain --seed 5 --width 32 --threads "
                               "1 --quiet --no-preview"
                             : "--spp 1024 --integrator bdpt --plain --seed 5 --width 32 --threads "
                               "1 --quiet --no-preview";
    snprintf(line, sizeof line, "%s render %s %s --stats sfull.json -o sfull.exr", binary, scene,
             opts);
    CHECK(sh(line, err, sizeof err) == 0);
    snprintf(args, sizeof args,
             "render %s %s -o scut.exr --stats scut.json --checkpoint sck.bin --checkpoint-every 0",
             scene, opts);
    pid_t pid = start_mpirun(3, "", args, false);
    CHECK(pid > 0);
    for (int i = 0; i < 60000 && !exists("sck.bin"); i++)
        sleep_ms(1);
    for (int r = 0; r < 3; r++) {
        pid_t p = rank_pid(pid, r);
        CHECK(p > 0);
        if (p > 0)
            kill(p, SIGTERM);
    }
    int rc = wait_exit(pid);
    CHECK(rc == 143);
    exr_image img;
    memset(&img, 0, sizeof img);
    CHECK(load("scut.exr", &img));
    const char *intr = exr_image_attr(&img, "shadowlayers.interrupted");
    CHECK(intr && strcmp(intr, "1") == 0);
    exr_image_free(&img);
    snprintf(line, sizeof line,
             MPIRUN "-n 2 %s render %s %s -o sres.exr --stats sres.json --resume sck.bin", binary,
             scene, opts);
    rc = sh(line, err, sizeof err);
    CHECK(rc == 0);
    if (rc)
        fprintf(stderr, "%s\n", err);
    CHECK(identical("sfull.exr", "sres.exr"));
    unsigned long long full = stats_rays("sfull.json"), resumed = stats_rays("sres.json");
    printf("rays: %llu uninterrupted, %llu interrupted and resumed\n", full, resumed);
    CHECK(full > 0 && full == resumed);
}

static void test_dead_rank(void)
{
    char err[8192], line[4096], args[4096];
    const char *spp = quick ? "1024" : "4096";
    snprintf(args, sizeof args,
             "render %s --spp %s %s -o dead.exr --checkpoint ck2.bin --checkpoint-every 0", scene,
             spp, LONG);
    /* Open MPI ends the survivors of a dead rank with SIGTERM and, by default, SIGKILL 1 s
     * later; on a loaded machine rank 0 may need longer than that to notice the lost rank and
     * write, as README says of large frames. (Not for the tests above: the same setting also
     * delays the SIGTERM that mpirun forwards after SIGINT.) */
    pid_t pid = start_mpirun(3, "--mca odls_base_sigkill_timeout 10", args, true);
    CHECK(pid > 0);
    for (int i = 0; i < 60000 && !exists("ck2.bin"); i++)
        sleep_ms(1);
    pid_t victim = rank_pid(pid, 2);
    CHECK(victim > 0);
    if (victim > 0)
        kill(victim, SIGKILL);
    time_t t0 = time(NULL);
    int rc = wait_exit(pid);
    CHECK(rc != 0);
    CHECK(time(NULL) - t0 < 60); /* it did not hang */
    char p[512];
    snprintf(p, sizeof p, "%s/rank0.txt", dir);
    FILE *f = fopen(p, "rb");
    size_t len = f ? fread(err, 1, sizeof err - 1, f) : 0;
    err[len] = '\0';
    if (f)
        fclose(f);
    /* From rank 0, naming the rank, its tile and the checkpoint. */
    CHECK(strstr(err, "MPI rank 2 was lost") != NULL);
    CHECK(strstr(err, "tile") != NULL && strstr(err, "ck2.bin is usable") != NULL);
    CHECK(!exists("dead.exr"));
    /* The last checkpoint completes the frame, here without MPI. */
    snprintf(line, sizeof line, "%s render %s --spp %s %s -o dead_resumed.exr --resume ck2.bin",
             binary, scene, spp, LONG);
    CHECK(sh(line, err, sizeof err) == 0);
    CHECK(identical("full.exr", "dead_resumed.exr"));
}

static void test_no_mpi_message(void)
{
    char err[8192], line[4096];
    snprintf(line, sizeof line, "%s render %s --spp 2 %s -o quiet.exr", binary, scene, COMMON);
    CHECK(sh(line, err, sizeof err) == 0);
    CHECK(err[0] == '\0');
}

int main(void)
{
    binary = getenv("SL_BINARY");
    const char *src = getenv("SL_SOURCE_DIR");
    quick = getenv("SL_TEST_QUICK") != NULL;
    if (!binary || !src) {
        printf("SL_BINARY or SL_SOURCE_DIR is not set; skipped\n");
        return 77;
    }
    if (system("command -v mpirun >/dev/null 2>&1") != 0) {
        printf("mpirun is not installed (make deps installs openmpi-bin); skipped\n");
        return 77;
    }
    snprintf(scene, sizeof scene, "%s/scenes/demo.pbrt", src);
    snprintf(dir, sizeof dir, "/tmp/sl_mpi_XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    error_set_quiet(true);
    test_no_mpi_message();
    test_identical();
    test_interrupt_resume();
    test_signal_ranks();
    test_dead_rank();
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_mpi");
}
