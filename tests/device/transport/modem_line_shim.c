/* Test-only LD_PRELOAD shim: answers the serial-port ioctls a pseudo-terminal rejects, so that
 * libserialport can open the pty that umockdev puts behind an emulated /dev/ttyUSB0 (STYLE.md
 * "Facts already checked": sp_open calls TIOCMGET, which ptys reject with ENOTTY).
 *
 * Only pty slaves (Unix98 major 136–143) are touched. umockdev 0.17 routes every ioctl() on a
 * device node of its test bed to its ioctl emulation, which knows nothing of ttys and fails even
 * FIONREAD and TCGETS2 (glibc's tcgetattr/tcsetattr escape it because they call the kernel
 * directly). So on a pty slave the shim asks the kernel itself, and only if the kernel rejects the
 * request with ENOTTY/EINVAL does it emulate: modem lines (TIOCMGET/SET/BIS/BIC) and the
 * serial_struct (TIOCGSERIAL/TIOCSSERIAL, which carries ASYNC_LOW_LATENCY), kept per device so a
 * test can read back what the transport set through a second descriptor of the same port.
 *
 * GAITD_SHIM_SERIAL_STRUCT selects how TIOCGSERIAL/TIOCSSERIAL behave, read on every call:
 *   unset/"keep" - emulated, flags kept;  "none" - not emulated (ENOTTY, like a driver without it);
 *   "drop"       - TIOCSSERIAL succeeds but the flags are not kept (a driver that ignores them).
 *
 * This library must come before libumockdev-preload in LD_PRELOAD so that its ioctl() is the one
 * programs call; everything that is not a pty slave goes on to umockdev's. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <linux/serial.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/sysmacros.h>
#include <unistd.h>

typedef int (*ioctl_function)(int, unsigned long, ...);

enum { kMaxDevices = 16 };

struct DeviceState {
  dev_t device;
  int modem_bits;
  struct serial_struct serial;
};

static struct DeviceState g_devices[kMaxDevices];
static int g_device_count;
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;

static int is_pty_slave(int fd, dev_t* device) {
  struct stat info;
  if (fstat(fd, &info) != 0 || !S_ISCHR(info.st_mode)) return 0;
  const unsigned int major_number = major(info.st_rdev);
  *device = info.st_rdev;
  return major_number >= 136 && major_number <= 143;
}

/* Called with g_lock held. NULL when the table is full (the ioctl then fails as it would have). */
static struct DeviceState* state_for(dev_t device) {
  for (int i = 0; i < g_device_count; ++i) {
    if (g_devices[i].device == device) return &g_devices[i];
  }
  if (g_device_count == kMaxDevices) return NULL;
  struct DeviceState* state = &g_devices[g_device_count++];
  memset(state, 0, sizeof *state);
  state->device = device;
  state->modem_bits = TIOCM_DSR | TIOCM_CTS | TIOCM_CD;
  state->serial.type = PORT_16550A;
  state->serial.line = (int)minor(device);
  state->serial.baud_base = 24000000; /* FTDI FT232R: 48 MHz / 2 */
  state->serial.xmit_fifo_size = 256;
  return state;
}

static const char* serial_mode(void) {
  const char* mode = getenv("GAITD_SHIM_SERIAL_STRUCT");
  return mode != NULL ? mode : "keep";
}

/* Returns 1 and sets *result if the request was emulated. */
static int emulate(struct DeviceState* state, unsigned long request, void* argument, int* result) {
  int* bits = (int*)argument;
  struct serial_struct* serial = (struct serial_struct*)argument;
  switch (request) {
    case TIOCMGET: *bits = state->modem_bits; break;
    case TIOCMSET: state->modem_bits = *bits; break;
    case TIOCMBIS: state->modem_bits |= *bits; break;
    case TIOCMBIC: state->modem_bits &= ~*bits; break;
    case TIOCGSERIAL:
      if (strcmp(serial_mode(), "none") == 0) return 0;
      *serial = state->serial;
      break;
    case TIOCSSERIAL:
      if (strcmp(serial_mode(), "none") == 0) return 0;
      if (strcmp(serial_mode(), "drop") != 0) state->serial.flags = serial->flags;
      break;
    default: return 0;
  }
  *result = 0;
  return 1;
}

int ioctl(int fd, unsigned long request, ...) {
  static ioctl_function next;
  if (next == NULL) next = (ioctl_function)dlsym(RTLD_NEXT, "ioctl");
  va_list arguments;
  va_start(arguments, request);
  void* argument = va_arg(arguments, void*);
  va_end(arguments);

  dev_t device;
  if (!is_pty_slave(fd, &device)) return next(fd, request, argument);
  const int saved_errno = errno;
  const long result = syscall(SYS_ioctl, fd, request, argument);
  if (result != -1 || (errno != ENOTTY && errno != EINVAL) || argument == NULL) return (int)result;
  const int failure_errno = errno;
  int emulated_result = -1;
  pthread_mutex_lock(&g_lock);
  struct DeviceState* state = state_for(device);
  const int emulated = state != NULL && emulate(state, request, argument, &emulated_result);
  pthread_mutex_unlock(&g_lock);
  errno = emulated ? saved_errno : failure_errno;
  return emulated ? emulated_result : -1;
}
