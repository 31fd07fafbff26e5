/* node_host: one simulated node speaking the bus protocol on a pseudo terminal.
 *
 *   node_host --node ADDR (--pty | --device PATH) [--sensor-raw N] [--motor-offset STEPS]
 *             [--boot N] [--control-stdin]
 *
 * --pty opens a new pseudo terminal and prints its path on the first line of stdout;
 * --device uses an existing one (e.g. the far end of os.openpty()).  The node's
 * configuration is entry ADDR of the robot header it was built with (ROBOT_HEADER).
 * Time runs with the wall clock, stepped a millisecond at a time, so the simulated stepper
 * moves at its real speed.  With --control-stdin the process reads commands from stdin
 * ("raw N" sets the sensor reading, "where" prints the motor's real place and the node's
 * step counter, "quit") and exits when stdin closes.  With --device the
 * process exits when the far end of the terminal closes (a hang-up, or a read error).
 * --boot sets the boot count READ_STATE reports (default: from the process id, so that a
 * restarted node_host reads as a restarted node).
 */
#define _DEFAULT_SOURCE
#define _XOPEN_SOURCE 600
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "hal.h"
#include "hal_host.h"
#include "node.h"
#include ROBOT_HEADER_STR

static const mperl_node_config_t nodes[MPERL_NODE_COUNT] = MPERL_NODE_TABLE;
static const char *const names[MPERL_NODE_COUNT] = MPERL_NODE_NAMES;
static volatile sig_atomic_t running = 1;
static node_t *active; /* the node, for the "where" control command */

static void on_signal(int sig)
{
    (void)sig;
    running = 0;
}

static void make_raw(int fd)
{
    struct termios t;
    if (tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        cfsetispeed(&t, B115200);
        cfsetospeed(&t, B115200);
        tcsetattr(fd, TCSANOW, &t);
    }
}

static uint64_t wall_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000u + (uint64_t)ts.tv_nsec / 1000000u;
}

static int usage(const char *argv0)
{
    fprintf(stderr,
            "usage: %s --node ADDR (--pty | --device PATH) [--sensor-raw N]\n"
            "          [--motor-offset STEPS] [--boot N] [--control-stdin]\n"
            "  ADDR is 1..%d, the nodes of %s\n",
            argv0, MPERL_NODE_COUNT, MPERL_MODULE);
    return 2;
}

static void control_line(char *line)
{
    long v;
    if (sscanf(line, "raw %ld", &v) == 1) {
        hal_host.sensor_raw = (int32_t)v;
    } else if (strncmp(line, "where", 5) == 0) {
        /* The simulated motor's real place and the node's counter, for the tests. */
        printf("motor %ld counter %ld\n", (long)hal_host.motor_pos,
               (long)(active ? active->stepper.pos : 0));
        fflush(stdout);
    } else if (strncmp(line, "quit", 4) == 0) {
        running = 0;
    }
}

int main(int argc, char **argv)
{
    static node_t node;
    int address = 0, use_pty = 0, control = 0, fd = -1, hold = -1, i;
    const char *device = NULL;
    long sensor_raw = 0, motor_offset = 0, boot = -1;
    char line[128];
    size_t line_len = 0;
    uint64_t start;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--node") == 0 && i + 1 < argc) {
            address = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--pty") == 0) {
            use_pty = 1;
        } else if (strcmp(argv[i], "--device") == 0 && i + 1 < argc) {
            device = argv[++i];
        } else if (strcmp(argv[i], "--sensor-raw") == 0 && i + 1 < argc) {
            sensor_raw = strtol(argv[++i], NULL, 0);
        } else if (strcmp(argv[i], "--motor-offset") == 0 && i + 1 < argc) {
            motor_offset = strtol(argv[++i], NULL, 0);
        } else if (strcmp(argv[i], "--boot") == 0 && i + 1 < argc) {
            boot = strtol(argv[++i], NULL, 0);
        } else if (strcmp(argv[i], "--control-stdin") == 0) {
            control = 1;
        } else {
            return usage(argv[0]);
        }
    }
    if (address < 1 || address > MPERL_NODE_COUNT || use_pty == (device != NULL)) {
        return usage(argv[0]);
    }
    if (use_pty) {
        fd = posix_openpt(O_RDWR | O_NOCTTY);
        if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) {
            perror("posix_openpt");
            return 1;
        }
        /* Hold the slave open so the master never reads EIO between host connections. */
        hold = open(ptsname(fd), O_RDWR | O_NOCTTY);
        if (hold >= 0) {
            make_raw(hold);
        }
        printf("%s\n", ptsname(fd));
    } else {
        fd = open(device, O_RDWR | O_NOCTTY);
        if (fd < 0) {
            perror(device);
            return 1;
        }
        make_raw(fd);
        printf("%s\n", device);
    }
    fflush(stdout);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);

    hal_host_reset();
    hal_host.tx_fd = fd;
    hal_host.sensor_raw = (int32_t)sensor_raw;
    hal_host.boot_count = (uint16_t)(boot >= 0 ? boot : (long)getpid());
    node_init(&node, &nodes[address - 1], 0, 0);
    hal_host.motor_pos = node.stepper.pos + (int32_t)motor_offset;
    hal_host.has_endstop = nodes[address - 1].has_endstop;
    hal_host.endstop_at = node.lo_steps;
    node_attach(&node);
    active = &node;
    fprintf(stderr, "node_host: %s node %d (%s) on %s\n", MPERL_MODULE, address,
            names[address - 1], use_pty ? ptsname(fd) : device);

    start = wall_ms();
    while (running) {
        struct pollfd p[2];
        uint8_t buf[256];
        uint64_t now;
        int n, timeout = stepper_moving(&node.stepper) || node.homing ? 1 : 10;
        p[0].fd = fd;
        p[0].events = POLLIN;
        p[1].fd = control ? 0 : -1;
        p[1].events = POLLIN;
        n = poll(p, 2, timeout);
        if (n < 0 && errno != EINTR) {
            break;
        }
        now = wall_ms() - start;
        /* Catch the simulation up with the wall clock, a millisecond at a time. */
        while (hal_host.now_ms < now) {
            int t;
            hal_host.now_ms++;
            for (t = 0; t < STEPPER_TICK_HZ / STEPPER_CONTROL_HZ; t++) {
                node_timer_tick();
            }
            node_service(&node);
        }
        if (n > 0 && (p[0].revents & (POLLIN | POLLHUP | POLLERR | POLLNVAL))) {
            ssize_t got = read(fd, buf, sizeof buf);
            if (got > 0) {
                hal_host_rx_push(buf, (uint16_t)got);
            } else if (got == 0 || (errno != EINTR && errno != EAGAIN)) {
                /* The far end closed (EIO on a pty): nobody will talk to this node again,
                 * and poll would report the hang-up at once, forever. */
                fprintf(stderr, "node_host: node %d: %s closed, exiting\n", address,
                        use_pty ? ptsname(fd) : device);
                break;
            }
        }
        if (n > 0 && control && (p[1].revents & (POLLIN | POLLHUP))) {
            char c;
            ssize_t got = read(0, &c, 1);
            if (got <= 0) {
                break; /* the controlling process is gone */
            }
            if (c == '\n' || line_len + 1 >= sizeof line) {
                line[line_len] = '\0';
                control_line(line);
                line_len = 0;
            } else {
                line[line_len++] = c;
            }
        }
        node_service(&node);
    }
    if (hold >= 0) {
        close(hold);
    }
    close(fd);
    return 0;
}
