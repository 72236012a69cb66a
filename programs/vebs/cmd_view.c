/* vebs view RESULT.glb: shows a GLB in the libvebs viewer (docs/viewer, a static three.js page), either
 * served by a minimal HTTP server on the loopback address until interrupted, or written as a folder
 * that any static web server can serve (module scripts do not load from file:// pages). */
#include "cli_files.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "commands.h"
#include "vebs/vebs.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#define GLB_URL "result.glb"
#define REPORT_URL "report.json"

typedef struct {
    const char *glb, *report, *out;
    int32_t port;
} options;

static const cli_option OPTIONS[] = {
    {.kind = CLI_OPERAND, .value = "RESULT.glb", .flags = CLI_REQUIRED,
     .help = "the GLB to show", .offset = offsetof(options, glb)},
    {.kind = CLI_TEXT, .name = "--report", .value = "REPORT.json",
     .help = "a report: the triangles it lists as intersecting are shown in red",
     .offset = offsetof(options, report)},
    {.kind = CLI_I32, .name = "--port", .value = "N", .help = "the port served (default 8000; 0 picks a free port)",
     .offset = offsetof(options, port), .min = 0, .max = 65535,
     .invalid = "--port takes a number from 0 to 65535, not '%s'"},
    {.kind = CLI_TEXT, .name = "--out", .value = "DIR",
     .help = "writes the page, three.js, RESULT.glb and the report into DIR instead, and prints how to serve "
             "and open it",
     .offset = offsetof(options, out)},
};

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* A folder holding the staged viewer (index.html, viewer.js, three/), or NULL. Newly allocated. */
static char *find_viewer(void)
{
    char candidates[3][PATH_MAX];
    int count = 0;
    const char *env = getenv("VEBS_VIEWER_DIR");
    if (env && env[0])
        snprintf(candidates[count++], PATH_MAX, "%s", env);
    char exe[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        exe[n] = '\0';
        char *slash = strrchr(exe, '/');
        if (slash) {
            *slash = '\0';
            snprintf(candidates[count++], PATH_MAX, "%.*s/viewer", PATH_MAX - 16, exe);
            snprintf(candidates[count++], PATH_MAX, "%.*s/../share/vebs/viewer", PATH_MAX - 32, exe);
        }
    }
    for (int i = 0; i < count; i++) {
        char *index = cli_join(candidates[i], "index.html"), *three = cli_join(candidates[i], "three/build/three.module.js");
        int ok = is_file(index) && is_file(three);
        free(index), free(three);
        if (ok)
            return strdup(candidates[i]);
    }
    return NULL;
}

/* ---------------------------------------------------------------------------------------------- */
/* Writing the folder                                                                              */
/* ---------------------------------------------------------------------------------------------- */

static int copy_file(const char *from, const char *to)
{
    FILE *in = fopen(from, "rb");
    if (!in)
        return -1;
    FILE *out = fopen(to, "wb");
    if (!out) {
        fclose(in);
        return -1;
    }
    char buffer[65536];
    size_t k;
    int failed = 0;
    while ((k = fread(buffer, 1, sizeof buffer, in)) > 0)
        failed |= fwrite(buffer, 1, k, out) != k;
    failed |= ferror(in);
    fclose(in);
    failed |= fclose(out) != 0;
    return failed ? -1 : 0;
}

/* Copies the folder `from` into `to` (created), recursively; returns 0 or -1 with errno set. */
static int copy_tree(const char *from, const char *to)
{
    if (cli_make_dir(to) != 0)
        return -1;
    DIR *dir = opendir(from);
    if (!dir)
        return -1;
    int status = 0;
    struct dirent *e;
    while (status == 0 && (e = readdir(dir)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        char *a = cli_join(from, e->d_name), *b = cli_join(to, e->d_name);
        struct stat st;
        if (stat(a, &st) != 0)
            status = -1;
        else if (S_ISDIR(st.st_mode))
            status = copy_tree(a, b);
        else if (S_ISREG(st.st_mode))
            status = copy_file(a, b);
        free(a), free(b);
    }
    closedir(dir);
    return status;
}

static int write_folder(const char *viewer, const char *glb, const char *report, const char *out)
{
    char *glb_to = cli_join(out, GLB_URL), *report_to = cli_join(out, REPORT_URL);
    int failed = copy_tree(viewer, out) != 0 || copy_file(glb, glb_to) != 0 || (report && copy_file(report, report_to) != 0);
    free(glb_to), free(report_to);
    if (failed) {
        fprintf(stderr, "vebs view: cannot write the viewer into '%s': %s\n", out, strerror(errno));
        return 1;
    }
    printf("vebs view: wrote the viewer with %s into %s\n"
           "  serve it:  python3 -m http.server --directory %s --bind 127.0.0.1 8000\n"
           "  then open: http://127.0.0.1:8000/?src=" GLB_URL "%s\n",
           glb, out, out, report ? "&report=" REPORT_URL : "");
    return 0;
}

/* ---------------------------------------------------------------------------------------------- */
/* Serving: one request per connection, GET only, files of the viewer folder plus the two inputs   */
/* ---------------------------------------------------------------------------------------------- */

static const char *content_type(const char *path)
{
    static const struct {
        const char *ending, *type;
    } types[] = {{".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
                 {".json", "application/json"}, {".glb", "model/gltf-binary"}, {".png", "image/png"},
                 {".css", "text/css"}};
    size_t n = strlen(path);
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++) {
        size_t k = strlen(types[i].ending);
        if (n >= k && strcmp(path + n - k, types[i].ending) == 0)
            return types[i].type;
    }
    return "application/octet-stream";
}

static void send_all(int fd, const void *data, size_t size)
{
    const char *p = data;
    while (size > 0) {
        ssize_t k = send(fd, p, size, 0);
        if (k <= 0)
            return; /* the client went away */
        p += k, size -= (size_t)k;
    }
}

static void respond_status(int fd, const char *status)
{
    char head[256];
    int n = snprintf(head, sizeof head, "HTTP/1.0 %s\r\nContent-Type: text/plain\r\nContent-Length: %zu\r\n"
                     "Connection: close\r\n\r\n%s\n", status, strlen(status) + 1, status);
    send_all(fd, head, (size_t)n);
}

static void respond_file(int fd, const char *path)
{
    FILE *f = fopen(path, "rb");
    struct stat st;
    if (!f || fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        if (f)
            fclose(f);
        respond_status(fd, "404 Not Found");
        return;
    }
    char head[256];
    int n = snprintf(head, sizeof head, "HTTP/1.0 200 OK\r\nContent-Type: %s\r\nContent-Length: %lld\r\n"
                     "Cache-Control: no-store\r\nConnection: close\r\n\r\n", content_type(path), (long long)st.st_size);
    send_all(fd, head, (size_t)n);
    char buffer[65536];
    size_t k;
    while ((k = fread(buffer, 1, sizeof buffer, f)) > 0)
        send_all(fd, buffer, k);
    fclose(f);
}

/* A request path is served from the viewer folder only if it is made of safe characters and has no
 * ".." segment, so nothing outside the folder can be read. */
static int safe_path(const char *p)
{
    if (strstr(p, "..") != NULL)
        return 0;
    for (; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || strchr("._-/", *p)))
            return 0;
    return 1;
}

static void serve_one(int fd, const char *viewer, const char *glb, const char *report)
{
    char request[8192];
    size_t used = 0;
    while (used < sizeof request - 1) {
        ssize_t k = recv(fd, request + used, sizeof request - 1 - used, 0);
        if (k <= 0)
            return;
        used += (size_t)k;
        request[used] = '\0';
        if (strstr(request, "\r\n\r\n"))
            break;
    }
    char method[8], target[2048];
    if (sscanf(request, "%7s %2047s", method, target) != 2) {
        respond_status(fd, "400 Bad Request");
        return;
    }
    if (strcmp(method, "GET") != 0) {
        respond_status(fd, "405 Method Not Allowed");
        return;
    }
    char *query = strchr(target, '?');
    if (query)
        *query = '\0';
    const char *path = target[0] == '/' ? target + 1 : target;
    if (path[0] == '\0')
        path = "index.html";
    if (strcmp(path, GLB_URL) == 0) {
        respond_file(fd, glb);
    } else if (strcmp(path, REPORT_URL) == 0 && report) {
        respond_file(fd, report);
    } else if (safe_path(path)) {
        char *file = cli_join(viewer, path);
        respond_file(fd, file);
        free(file);
    } else {
        respond_status(fd, "404 Not Found");
    }
}

static int serve(const char *viewer, const char *glb, const char *report, int32_t port)
{
    signal(SIGPIPE, SIG_IGN); /* a browser closing a connection early must not end the server */
    int server = socket(AF_INET, SOCK_STREAM, 0);
    if (server < 0) {
        fprintf(stderr, "vebs view: cannot open a socket: %s\n", strerror(errno));
        return 1;
    }
    int yes = 1;
    setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    struct sockaddr_in address = {0};
    address.sin_family = AF_INET;
    address.sin_port = htons((uint16_t)port);
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK); /* this machine only */
    socklen_t length = sizeof address;
    if (bind(server, (struct sockaddr *)&address, sizeof address) != 0 || listen(server, 16) != 0 ||
        getsockname(server, (struct sockaddr *)&address, &length) != 0) {
        fprintf(stderr, "vebs view: cannot listen on 127.0.0.1:%d: %s (choose another --port, or 0)\n", port,
                strerror(errno));
        close(server);
        return 1;
    }
    printf("vebs view: serving %s%s%s\n  open http://127.0.0.1:%d/?src=" GLB_URL "%s\n  (Ctrl-C stops)\n", glb,
           report ? " with " : "", report ? report : "", ntohs(address.sin_port), report ? "&report=" REPORT_URL : "");
    fflush(stdout);
    for (;;) {
        int client = accept(server, NULL, NULL);
        if (client < 0) {
            if (errno == EINTR)
                continue;
            fprintf(stderr, "vebs view: accept failed: %s\n", strerror(errno));
            close(server);
            return 1;
        }
        serve_one(client, viewer, glb, report);
        close(client);
    }
}

static int run_command(int argc, char **argv)
{
    options o = {.port = 8000};
    int code = cli_parse(&cmd_view, argc, argv, &o);
    if (code != 0)
        return code;
    if (!o.glb) {
        cli_usage(stdout, argv[0], &cmd_view);
        return 2;
    }
    const char *glb = o.glb, *report = o.report;
    FILE *f = fopen(glb, "rb");
    unsigned char magic[4] = {0};
    int readable = f && fread(magic, 1, 4, f) == 4;
    if (f)
        fclose(f);
    if (!readable || memcmp(magic, "glTF", 4) != 0) {
        fprintf(stderr, "vebs view: '%s' %s\n", glb, readable ? "is not a GLB file (no glTF header)" : "cannot be read");
        return 1;
    }
    if (report && !is_file(report)) {
        fprintf(stderr, "vebs view: the report '%s' cannot be read\n", report);
        return 1;
    }
    char *viewer = find_viewer();
    if (!viewer) {
        fprintf(stderr, "vebs view: the viewer page is not staged: run tests/gltf/setup.sh SOURCE_DIR BUILD_DIR "
                        "(needs node and npm), or set VEBS_VIEWER_DIR to a folder with index.html, viewer.js and "
                        "three/\n");
        return 1;
    }
    code = o.out ? write_folder(viewer, glb, report, o.out) : serve(viewer, glb, report, o.port);
    free(viewer);
    return code;
}

const cli_command cmd_view = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description =
        "  serves the libvebs viewer and RESULT.glb on http://127.0.0.1:N/ (default 8000; 0 picks a\n"
        "  free port) until interrupted, and prints the address to open: a slider per blendshape,\n"
        "  the virtual edges as lines, and the triangles REPORT.json lists as intersecting in red.\n",
    .notes = "  The viewer's files come from $VEBS_VIEWER_DIR, else viewer/ next to this program, else\n"
             "  ../share/vebs/viewer from it (tests/gltf/setup.sh stages them in the build tree).\n",
    .unknown = "unknown option '%s' (see vebs view --help)",
    /* given the extra GLB and the first: POSIX numbered arguments name the first first */
    .extra = "one GLB file at a time ('%2$s' and '%1$s' given)",
};
