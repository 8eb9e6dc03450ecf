/*
 * hs_fw_host: the hilstation firmware core (fw/) running as a device on a Linux pseudo-terminal.
 *
 * The host side opens the printed /dev/pts/N (or the --link path) like a USB serial port. This file is
 * the HAL (hs_hal.h) for Linux plus a select() loop; the protocol behaviour is entirely the core's, the
 * same code the Cortex-M3 build compiles. Usage: see usage() below or `hs_fw_host --help`.
 */
#define _DEFAULT_SOURCE 1
#define _XOPEN_SOURCE 600

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/ioctl.h>
#include <sys/select.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "hs_crc32.h"
#include "hs_fw.h"
#include "hs_hal.h"
#include "hs_messages.h"

/* hs_frame.c accepts a wrong CRC in a fuzzing build: never in something that talks to a host */
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
#error "FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION is for the fuzz/ targets only, not for a firmware image"
#endif

#define HOST_RECORD_BYTES 14 /* 7 x int16 little-endian: gyro x y z, accel x y z, temperature */
#define HOST_IDLE_US 10000   /* longest select() wait: the loop looks at the clock at least this often */
/* A level board at rest: zero rate, +1 g on z, 25 degC (raw = (25 - 35) * 280 - 13200). */
#define HOST_LEVEL_ACCEL_Z 256
#define HOST_LEVEL_TEMP_RAW (-16000)
/* --unplug-on: how long the host may still read what the pty holds when the link drops (wall time, as
 * hilstation/sim/serve.py gives it) before the pty goes away. */
#define HOST_UNPLUG_DRAIN_NS 500000000u

static const uint8_t host_default_uid[16] = {0x48, 0x53, 0x46, 0x57, 0x2D, 0x48, 0x4F, 0x53,
                                             0x54, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01};

/* ---------------------------------------------------------------------------------------------- */
/* state the HAL functions reach (one device per process)                                         */

static struct {
    int master;
    int slave;
    FILE *sensors;      /* NULL: the level board */
    int sensors_rewind; /* a regular file: start over at its end */
    int sensors_ended;
    const char *flash_path; /* NULL: flash in RAM */
    uint8_t flash_ram[HS_HAL_FLASH_SLOTS][HS_HAL_FLASH_SECTOR_BYTES];
    uint8_t uid[16];
    unsigned reboots;
    uint32_t boot_id; /* DEVICE_INFO.boot_id of the running boot; 0 before the first */
    int link_down; /* --unplug-on outage: whatever the core transmits is lost */
} host;

/* --unplug-on TYPE:N:S, the Python simulator's unplug_on fault (hilstation/sim/options.py RequestOutage):
 * when the N-th request frame of TYPE has been received (every frame the core takes as that request:
 * valid CRC, decodable payload, retries included, before HELLO too), the core executes it and the link
 * drops at once for S seconds of device time. The reply and everything sent meanwhile is lost; the pty
 * is closed (the host sees EIO, as when a USB cable is pulled) and a new one is opened afterwards, the
 * --link symlink re-pointed to it. The device keeps running throughout. Fires once.
 *
 * The core is not changed for this: the host runs a second frame decoder over the bytes it hands to
 * hs_fw_rx (only while the core listens, i.e. fw.ready, and restarted at every reboot as the core's own
 * is), so both see the same frames; the bytes after the triggering frame are not handed over. */
typedef enum { LINK_UP = 0, LINK_CLOSING, LINK_DOWN } host_link_state_t;

static struct {
    int armed; /* the outage has not fired yet */
    uint8_t type;
    uint32_t count;
    double seconds;
    uint32_t seen; /* request frames of type received so far */
    hs_decoder_t dec;
    unsigned dec_reboots; /* host.reboots when dec was last restarted */
    host_link_state_t state;
    uint64_t close_by_ns; /* LINK_CLOSING: the pty is closed by then even if the host did not read it all */
    uint64_t up_at_us;    /* device time the link comes back */
} unplug;

#define HOST_MSG(n) {#n, HS_MSG_##n}
/* every hs_msg_type_t (hs_messages.h, generated from messages.toml), by its MsgType name */
static const struct {
    const char *name;
    uint8_t type;
} host_msg_names[] = {
    HOST_MSG(HELLO),          HOST_MSG(DEVICE_INFO),       HOST_MSG(ACK),          HOST_MSG(NACK),
    HOST_MSG(LOG),            HOST_MSG(STREAM_START),      HOST_MSG(STREAM_STOP),  HOST_MSG(STATUS_REQUEST),
    HOST_MSG(SAMPLE),         HOST_MSG(STATUS),            HOST_MSG(PARAM_DESCRIBE), HOST_MSG(PARAM_DESCRIPTION),
    HOST_MSG(PARAM_GET),      HOST_MSG(PARAM_VALUE),       HOST_MSG(PARAM_SET),    HOST_MSG(PARAM_SET_RESULT),
    HOST_MSG(TXN_BEGIN),      HOST_MSG(TXN_COMMIT),        HOST_MSG(TXN_ABORT),    HOST_MSG(TXN_RESULT),
    HOST_MSG(SAVE),           HOST_MSG(SAVE_RESULT),       HOST_MSG(LOAD_DEFAULTS), HOST_MSG(REBOOT),
};
#undef HOST_MSG

static volatile sig_atomic_t host_stop;

static void host_on_signal(int sig)
{
    (void)sig;
    host_stop = 1;
}

/* ---------------------------------------------------------------------------------------------- */
/* the HAL                                                                                        */

size_t hs_hal_uart_write(const uint8_t *data, size_t len)
{
    ssize_t n;
    if (host.link_down) {
        return len; /* the cable is out: the UART sends into nothing */
    }
    n = write(host.master, data, len);
    if (n < 0) {
        /* EAGAIN: the pty is full (nobody reads); EIO: no slave open. Either way: try again later. */
        return 0u;
    }
    return (size_t)n;
}

bool hs_hal_sensors_init(hs_hal_sensor_ids_t *ids)
{
    ids->gyro_chip_id = 0x69; /* ITG-3200 with AD0 high, as on the reference board */
    ids->accel_chip_id = 0xE5;
    return true;
}

void hs_hal_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg)
{
    /* the records are already at the output rate: nothing to configure */
    (void)divider;
    (void)gyro_dlpf_cfg;
}

unsigned hs_hal_read_sensors(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    uint8_t rec[HOST_RECORD_BYTES];
    int i;
    if (host.sensors == NULL) {
        gyro[0] = gyro[1] = gyro[2] = 0;
        accel[0] = accel[1] = 0;
        accel[2] = HOST_LEVEL_ACCEL_Z;
        *temp = HOST_LEVEL_TEMP_RAW;
        return 0u;
    }
    if (host.sensors_ended) {
        return HS_HAL_NO_SAMPLE;
    }
    if (fread(rec, 1, sizeof rec, host.sensors) != sizeof rec) {
        if (!host.sensors_rewind) {
            host.sensors_ended = 1; /* a pipe ended: no more samples, the device keeps answering */
            return HS_HAL_NO_SAMPLE;
        }
        rewind(host.sensors);
        if (fread(rec, 1, sizeof rec, host.sensors) != sizeof rec) {
            host.sensors_ended = 1; /* shorter than one record */
            return HS_HAL_NO_SAMPLE;
        }
    }
    for (i = 0; i < 3; ++i) {
        gyro[i] = (int16_t)(uint16_t)(rec[2 * i] | rec[2 * i + 1] << 8);
        accel[i] = (int16_t)(uint16_t)(rec[6 + 2 * i] | rec[6 + 2 * i + 1] << 8);
    }
    *temp = (int16_t)(uint16_t)(rec[12] | rec[13] << 8);
    return 0u;
}

static bool host_flash_io(uint8_t slot, uint32_t offset, void *buf, size_t len, int writing)
{
    int fd;
    ssize_t n;
    if (slot >= HS_HAL_FLASH_SLOTS || offset > HS_HAL_FLASH_SECTOR_BYTES || len > HS_HAL_FLASH_SECTOR_BYTES - offset) {
        return false;
    }
    if (host.flash_path == NULL) {
        if (writing) {
            memcpy(&host.flash_ram[slot][offset], buf, len);
        } else {
            memcpy(buf, &host.flash_ram[slot][offset], len);
        }
        return true;
    }
    fd = open(host.flash_path, writing ? O_WRONLY : O_RDONLY);
    if (fd < 0) {
        return false;
    }
    if (writing) {
        n = pwrite(fd, buf, len, (off_t)slot * HS_HAL_FLASH_SECTOR_BYTES + offset);
        if (n == (ssize_t)len && fsync(fd) != 0) {
            n = -1; /* survives a crash of this process, like the board's own flash */
        }
    } else {
        n = pread(fd, buf, len, (off_t)slot * HS_HAL_FLASH_SECTOR_BYTES + offset);
    }
    close(fd);
    return n == (ssize_t)len;
}

bool hs_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *dst, size_t len)
{
    return host_flash_io(slot, offset, dst, len, 0);
}

bool hs_hal_flash_erase(uint8_t slot)
{
    uint8_t ff[HS_HAL_FLASH_SECTOR_BYTES];
    memset(ff, 0xFF, sizeof ff);
    return host_flash_io(slot, 0u, ff, sizeof ff, 1);
}

bool hs_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *src, size_t len)
{
    uint8_t page[HS_HAL_FLASH_SECTOR_BYTES];
    if (len > sizeof page || offset % HS_HAL_FLASH_PAGE_BYTES != 0u || len % HS_HAL_FLASH_PAGE_BYTES != 0u) {
        return false;
    }
    memcpy(page, src, len);
    return host_flash_io(slot, offset, page, len, 1);
}

uint32_t hs_hal_boot_id(void)
{
    /* the first boot of the process starts from the clock and the pid (a new process is a power cycle), each
     * REBOOT after it counts on */
    if (host.boot_id == 0u) {
        struct timespec ts;
        (void)clock_gettime(CLOCK_REALTIME, &ts);
        host.boot_id = hs_crc32(0u, (const uint8_t *)&ts, sizeof ts) ^ (uint32_t)getpid() * 2654435761u;
    } else {
        ++host.boot_id;
    }
    if (host.boot_id == 0u) {
        host.boot_id = 1u;
    }
    return host.boot_id;
}

void hs_hal_device_uid(uint8_t uid[16])
{
    memcpy(uid, host.uid, 16);
}

void hs_hal_reboot(void)
{
    /* the core re-initialises itself when this returns; the pty, sensors and flash stay */
    ++host.reboots;
}

/* ---------------------------------------------------------------------------------------------- */
/* setup                                                                                          */

static void usage(FILE *out)
{
    fprintf(out,
            "usage: hs_fw_host [--link PATH] [--sensors FILE|-] [--flash FILE] [--speed N] [--uid HEX32]\n"
            "                  [--boot-ms N] [--fault-filter] [--unplug-on TYPE:N:S]\n"
            "Runs the hilstation firmware core as a device on a pseudo-terminal and prints one line\n"
            "'pty /dev/pts/N'. SIGTERM or SIGINT stop it (exit 0).\n"
            "  --link PATH     also make PATH a symlink to the pty (replaced atomically)\n"
            "  --sensors FILE  raw sensor records, one per produced sample: 7 little-endian int16\n"
            "                  (gyro x y z, accel x y z, temperature raw), 14 bytes each. A regular file\n"
            "                  is rewound at its end; '-' reads stdin, and when it ends the device stops\n"
            "                  producing samples but keeps answering. Records are read when a sample is\n"
            "                  due (a pipe must keep up). Default: a level board at rest, gyro 0 0 0,\n"
            "                  accel 0 0 256 (1 g on z), temperature -16000 (25 degC), no noise.\n"
            "  --flash FILE    the two 4096-byte flash sectors in FILE (created, 0xFF, if missing or of\n"
            "                  another size; the same format as the Python simulator's). Default: RAM,\n"
            "                  lost at exit, kept across REBOOT.\n"
            "  --speed N       device time runs N times as fast as the monotonic clock (default 1)\n"
            "  --uid HEX32     device unique id, 16 bytes as 32 hex digits (default 48534657...01)\n"
            "  --boot-ms N     time from reset until the device answers (default 300)\n"
            "  --fault-filter  a deliberately wrong device for tests: the complementary filter uses\n"
            "                  b - 0.01; everything else unchanged\n"
            "  --unplug-on TYPE:N:S  when the N-th request frame of type TYPE (a MsgType name, e.g.\n"
            "                  PARAM_SET; retries count) has been received, the link drops for S seconds:\n"
            "                  the request is executed, its reply and all output meanwhile are lost, the\n"
            "                  pty goes away (EIO). Then a new pty is opened (printed again as\n"
            "                  'pty /dev/pts/N', --link re-pointed); the device runs on throughout. Once.\n");
}

static int parse_uid(const char *hex, uint8_t uid[16])
{
    int i;
    if (strlen(hex) != 32u) {
        return -1;
    }
    for (i = 0; i < 16; ++i) {
        char byte[3] = {hex[2 * i], hex[2 * i + 1], '\0'};
        char *end = NULL;
        long v = strtol(byte, &end, 16);
        if (end != byte + 2) {
            return -1;
        }
        uid[i] = (uint8_t)v;
    }
    return 0;
}

/* TYPE:N:S for --unplug-on; 0, or -1 after printing why. */
static int parse_unplug(const char *text)
{
    char name[32];
    const char *c1 = strchr(text, ':');
    const char *c2 = c1 != NULL ? strchr(c1 + 1, ':') : NULL;
    char *end = NULL;
    unsigned long n;
    double s;
    size_t i, name_len;
    int found = -1;
    if (c1 == NULL || c2 == NULL || strchr(c2 + 1, ':') != NULL || (name_len = (size_t)(c1 - text)) == 0u ||
        name_len >= sizeof name) {
        goto bad;
    }
    memcpy(name, text, name_len);
    name[name_len] = '\0';
    errno = 0;
    n = strtoul(c1 + 1, &end, 10);
    if (end == c1 + 1 || end != c2 || errno != 0 || n < 1u || n > 0xFFFFFFFFu || c1[1] == '-') {
        goto bad;
    }
    s = strtod(c2 + 1, &end);
    if (end == c2 + 1 || *end != '\0' || !(s > 0.0 && s <= 86400.0)) {
        goto bad;
    }
    for (i = 0; i < sizeof host_msg_names / sizeof host_msg_names[0]; ++i) {
        if (strcasecmp(name, host_msg_names[i].name) == 0) {
            found = (int)i;
        }
    }
    if (found < 0) {
        fprintf(stderr, "hs_fw_host: --unplug-on: unknown message type %s (a request type such as PARAM_SET)\n",
                name);
        return -1;
    }
    if (!hs_msg_is_request(host_msg_names[found].type)) {
        fprintf(stderr, "hs_fw_host: --unplug-on: %s is sent by the device, not a request: it would never fire\n",
                host_msg_names[found].name);
        return -1;
    }
    unplug.armed = 1;
    unplug.type = host_msg_names[found].type;
    unplug.count = (uint32_t)n;
    unplug.seconds = s;
    return 0;
bad:
    fprintf(stderr, "hs_fw_host: --unplug-on wants TYPE:N:S (request type, N >= 1, 0 < S <= 86400 seconds, "
                    "e.g. PARAM_SET:3:2), got %s\n",
            text);
    return -1;
}

static int open_flash_file(const char *path)
{
    struct stat st;
    int fd = open(path, O_RDWR | O_CREAT, 0644);
    if (fd < 0) {
        fprintf(stderr, "hs_fw_host: cannot open flash file %s: %s\n", path, strerror(errno));
        return -1;
    }
    if (fstat(fd, &st) == 0 && st.st_size != (off_t)(HS_HAL_FLASH_SLOTS * HS_HAL_FLASH_SECTOR_BYTES)) {
        uint8_t ff[HS_HAL_FLASH_SECTOR_BYTES];
        unsigned s;
        memset(ff, 0xFF, sizeof ff);
        /* as FileFlash: a missing or wrong-sized file becomes blank (erased) flash */
        if (ftruncate(fd, 0) != 0) {
            close(fd);
            return -1;
        }
        for (s = 0; s < HS_HAL_FLASH_SLOTS; ++s) {
            if (pwrite(fd, ff, sizeof ff, (off_t)s * HS_HAL_FLASH_SECTOR_BYTES) != (ssize_t)sizeof ff) {
                fprintf(stderr, "hs_fw_host: cannot write flash file %s: %s\n", path, strerror(errno));
                close(fd);
                return -1;
            }
        }
        (void)fsync(fd);
    }
    close(fd);
    return 0;
}

static int open_pty(const char *link, char *name, size_t name_size)
{
    struct termios tio;
    const char *slave_name;
    int flags;
    host.master = posix_openpt(O_RDWR | O_NOCTTY);
    if (host.master < 0 || grantpt(host.master) != 0 || unlockpt(host.master) != 0 ||
        (slave_name = ptsname(host.master)) == NULL) {
        fprintf(stderr, "hs_fw_host: cannot open a pty: %s\n", strerror(errno));
        return -1;
    }
    if (strlen(slave_name) + 1u > name_size) {
        return -1;
    }
    strcpy(name, slave_name);
    /* keep the slave open: the pty then outlives every host that opens and closes it */
    host.slave = open(name, O_RDWR | O_NOCTTY);
    if (host.slave < 0 || tcgetattr(host.slave, &tio) != 0) {
        fprintf(stderr, "hs_fw_host: cannot open %s: %s\n", name, strerror(errno));
        return -1;
    }
    cfmakeraw(&tio);
    (void)tcsetattr(host.slave, TCSANOW, &tio);
    flags = fcntl(host.master, F_GETFL);
    (void)fcntl(host.master, F_SETFL, flags | O_NONBLOCK);
    if (link != NULL) {
        char tmp[4096];
        if (snprintf(tmp, sizeof tmp, "%s.tmp", link) >= (int)sizeof tmp) {
            return -1;
        }
        (void)unlink(tmp);
        /* symlink then rename: a reader never sees the name missing */
        if (symlink(name, tmp) != 0 || rename(tmp, link) != 0) {
            fprintf(stderr, "hs_fw_host: cannot link %s: %s\n", link, strerror(errno));
            return -1;
        }
    }
    return 0;
}

static uint64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

/* ---------------------------------------------------------------------------------------------- */

static hs_fw_t fw; /* static, as on the target: 5 KiB is too much for some stacks */
static uint64_t fw_now; /* device time the core has been run up to */

/* Runs the core up to device time now, draining the transmit ring every HOST_STEP_US of device time on
 * the way: after this process was descheduled for a while, the samples due meanwhile leave as a UART
 * would have sent them, instead of overflowing the 2048-byte ring in one burst. */
#define HOST_STEP_US 5000u
static void run_until(uint64_t now)
{
    while (fw_now + HOST_STEP_US < now) {
        fw_now += HOST_STEP_US;
        while (!hs_fw_poll(&fw, fw_now)) {
            hs_fw_tx_drain(&fw);
        }
        hs_fw_tx_drain(&fw);
    }
    if (now > fw_now) {
        fw_now = now;
    }
    while (!hs_fw_poll(&fw, fw_now)) {
        hs_fw_tx_drain(&fw);
    }
    hs_fw_tx_drain(&fw);
}

/* --unplug-on: the link drops now, right after the core took the triggering request. */
static void host_link_drop(void)
{
    unplug.armed = 0; /* fires once */
    unplug.state = LINK_CLOSING;
    host.link_down = 1;
    hs_fw_tx_drain(&fw); /* the reply, and whatever still waited in the ring, goes nowhere */
    unplug.close_by_ns = mono_ns() + HOST_UNPLUG_DRAIN_NS;
    unplug.up_at_us = fw_now + (uint64_t)(unplug.seconds * 1e6);
    fprintf(stderr, "hs_fw_host: link down for %g s\n", unplug.seconds);
}

/* Removes the --link symlink if it still names pty_name: only our own link, another device may have taken the
 * name. */
static void unlink_own(const char *link, const char *pty_name)
{
    char target[256];
    ssize_t len;
    if (link == NULL) {
        return;
    }
    len = readlink(link, target, sizeof target - 1u);
    if (len > 0) {
        target[len] = '\0';
        if (strcmp(target, pty_name) == 0) {
            (void)unlink(link);
        }
    }
}

/* During an outage: closes the pty once the host has read what it already held (the bytes delivered
 * before the cable was pulled; at most HOST_UNPLUG_DRAIN_NS), and opens a new one when the outage is
 * over. 0, or -1 when the new pty cannot be opened. */
static int host_link_step(const char *link, char *pty_name, size_t name_size)
{
    if (unplug.state == LINK_CLOSING) {
        int unread = 0;
        if (fw_now >= unplug.up_at_us || mono_ns() >= unplug.close_by_ns ||
            ioctl(host.slave, FIONREAD, &unread) != 0 || unread <= 0) {
            /* the device node goes away: a host holding it now gets EIO */
            (void)close(host.slave);
            (void)close(host.master);
            host.slave = host.master = -1;
            unplug.state = LINK_DOWN;
            /* and the link with it, as a udev name goes: left behind, it would name whichever pty takes
             * this one's number next (another device's, on a machine running several) */
            unlink_own(link, pty_name);
        }
    }
    if (unplug.state == LINK_DOWN && fw_now >= unplug.up_at_us) {
        if (open_pty(link, pty_name, name_size) != 0) {
            return -1;
        }
        host.link_down = 0;
        unplug.state = LINK_UP;
        printf("pty %s\n", pty_name);
        fflush(stdout);
        fprintf(stderr, "hs_fw_host: link up on %s\n", pty_name);
    }
    return 0;
}

/* Bytes the pty received, to the core. With --unplug-on armed, a second decoder (fed only while the core
 * listens, restarted after every reboot as the core's is) counts the request frames of the type; the
 * bytes after the triggering frame are never received, the link having dropped. */
static void host_rx(const uint8_t *buf, size_t len)
{
    size_t i, take = len;
    int fired = 0;
    if (unplug.armed && fw.ready) {
        if (unplug.dec_reboots != host.reboots) {
            hs_decoder_init(&unplug.dec); /* hs_fw_init restarted the core's decoder */
            unplug.dec_reboots = host.reboots;
        }
        for (i = 0; i < len && !fired; ++i) {
            hs_rx_frame_t f;
            hs_msg_t m;
            /* counted as the core counts a request: a valid frame whose payload decodes (else MALFORMED) */
            if (hs_decoder_push(&unplug.dec, buf[i], &f) == HS_RX_FRAME && f.header.msg_type == unplug.type &&
                hs_msg_decode(f.header.msg_type, f.payload, f.payload_len, &m) == HS_OK &&
                ++unplug.seen == unplug.count) {
                take = i + 1u;
                fired = 1;
            }
        }
    }
    hs_fw_rx(&fw, buf, take, fw_now);
    if (fired) {
        host_link_drop();
    }
}

int main(int argc, char **argv)
{
    const char *link = NULL, *sensors = NULL;
    double speed = 1.0;
    long boot_ms = 300;
    int fault = 0, i;
    char pty_name[256];
    hs_fw_config_t cfg;
    uint64_t start_ns;
    struct sigaction sa;

    memcpy(host.uid, host_default_uid, sizeof host.uid);
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(a, "--fault-filter") == 0) {
            fault = 1;
            continue;
        }
        if (v == NULL) {
            usage(stderr);
            return 2;
        }
        ++i;
        if (strcmp(a, "--link") == 0) {
            link = v;
        } else if (strcmp(a, "--sensors") == 0) {
            sensors = v;
        } else if (strcmp(a, "--flash") == 0) {
            host.flash_path = v;
        } else if (strcmp(a, "--speed") == 0) {
            speed = strtod(v, NULL);
            if (!(speed > 0.0 && speed <= 1000.0)) {
                fprintf(stderr, "hs_fw_host: --speed must be in (0, 1000], got %s\n", v);
                return 2;
            }
        } else if (strcmp(a, "--uid") == 0) {
            if (parse_uid(v, host.uid) != 0) {
                fprintf(stderr, "hs_fw_host: --uid wants 32 hex digits, got %s\n", v);
                return 2;
            }
        } else if (strcmp(a, "--unplug-on") == 0) {
            if (parse_unplug(v) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--boot-ms") == 0) {
            boot_ms = strtol(v, NULL, 10);
            if (boot_ms < 0 || boot_ms > 60000) {
                fprintf(stderr, "hs_fw_host: --boot-ms must be 0..60000, got %s\n", v);
                return 2;
            }
        } else {
            usage(stderr);
            return 2;
        }
    }

    if (sensors != NULL) {
        struct stat st;
        host.sensors = strcmp(sensors, "-") == 0 ? stdin : fopen(sensors, "rb");
        if (host.sensors == NULL) {
            fprintf(stderr, "hs_fw_host: cannot open sensor file %s: %s\n", sensors, strerror(errno));
            return 2;
        }
        host.sensors_rewind = fstat(fileno(host.sensors), &st) == 0 && S_ISREG(st.st_mode);
    }
    if (host.flash_path != NULL && open_flash_file(host.flash_path) != 0) {
        return 2;
    }
    memset(host.flash_ram, 0xFF, sizeof host.flash_ram);
    if (open_pty(link, pty_name, sizeof pty_name) != 0) {
        return 1;
    }

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = host_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    cfg.boot_us = (uint32_t)boot_ms * 1000u;
    cfg.board_name = "hs_fw_host"; /* DEVICE_INFO board_name holds 16 bytes: "hilstation-fw-host" would not fit */
    cfg.capabilities = HS_CAPABILITY_TRANSACTIONS | HS_CAPABILITY_FLASH_SAVE | HS_CAPABILITY_DEVICE_FILTER |
                       HS_CAPABILITY_TEMPERATURE | HS_CAPABILITY_LOG_FRAMES | HS_CAPABILITY_REBOOT |
                       HS_CAPABILITY_SIMULATED; /* fed from a file, not sensors */
    cfg.test_cf_b_offset = fault ? -0.01f : 0.0f;
    start_ns = mono_ns();
    hs_fw_init(&fw, &cfg, 0u);

    printf("pty %s\n", pty_name);
    fflush(stdout);

    while (!host_stop) {
        fd_set rd, wr;
        struct timeval tv;
        uint64_t now = (uint64_t)((double)(mono_ns() - start_ns) * speed / 1000.0);
        uint64_t next, wait_us;
        int n;

        run_until(now);
        now = fw_now;
        if (unplug.state != LINK_UP) {
            if (host_link_step(link, pty_name, sizeof pty_name) != 0) {
                return 1;
            }
        }
        next = hs_fw_next_event_us(&fw);
        wait_us = next > now ? (uint64_t)((double)(next - now) / speed) : 0u;
        if (wait_us > HOST_IDLE_US) {
            wait_us = HOST_IDLE_US;
        }
        FD_ZERO(&rd);
        FD_ZERO(&wr);
        if (unplug.state == LINK_UP) { /* an outage reads nothing; its output is discarded as it comes */
            FD_SET(host.master, &rd);
            if (hs_fw_tx_pending(&fw) > 0u) {
                FD_SET(host.master, &wr);
            }
        }
        tv.tv_sec = 0;
        tv.tv_usec = (suseconds_t)wait_us;
        n = select(unplug.state == LINK_UP ? host.master + 1 : 0, &rd, &wr, NULL, &tv);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            perror("hs_fw_host: select");
            return 1;
        }
        if (n > 0 && unplug.state == LINK_UP && FD_ISSET(host.master, &rd)) {
            uint8_t buf[4096];
            ssize_t got = read(host.master, buf, sizeof buf);
            if (got > 0) {
                now = (uint64_t)((double)(mono_ns() - start_ns) * speed / 1000.0);
                /* time-driven work first: a request is handled between two samples at its arrival */
                run_until(now);
                host_rx(buf, (size_t)got);
            } else if (got < 0 && errno != EAGAIN && errno != EINTR && errno != EIO) {
                perror("hs_fw_host: read");
                return 1;
            }
            /* EIO (no host has the slave open) cannot last: this process holds the slave */
        }
        hs_fw_tx_drain(&fw);
    }
    unlink_own(link, pty_name);
    return 0;
}
