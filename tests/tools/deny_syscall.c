// Runs a command with some system calls refused, as a container's seccomp profile refuses them
// (Docker's default refuses io_uring with EPERM): installs a seccomp filter that answers the
// named calls with the errno given and lets every other call through, then execs COMMAND.
// For the tests of telerobotd's ways around a missing io_uring (stream_writes.test.mjs).
//   telerobot-test-deny-syscall NAME[,NAME...] ERRNO COMMAND [ARG...]
// NAME: io_uring_setup, io_uring_enter or io_uring_register; ERRNO: EPERM or ENOSYS.
#include <errno.h>
#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#if defined(__x86_64__)
#define ARCH AUDIT_ARCH_X86_64
#elif defined(__aarch64__)
#define ARCH AUDIT_ARCH_AARCH64
#else
#error "add this machine's AUDIT_ARCH"
#endif

static const struct {
  const char* name;
  int nr;
} known[] = {
    {"io_uring_setup", __NR_io_uring_setup},
    {"io_uring_enter", __NR_io_uring_enter},
    {"io_uring_register", __NR_io_uring_register},
};

static int number_of(const char* name) {
  for (size_t i = 0; i < sizeof known / sizeof known[0]; ++i)
    if (strcmp(known[i].name, name) == 0) return known[i].nr;
  return -1;
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s NAME[,NAME...] EPERM|ENOSYS COMMAND [ARG...]\n", argv[0]);
    return 2;
  }
  int err;
  if (strcmp(argv[2], "EPERM") == 0)
    err = EPERM;
  else if (strcmp(argv[2], "ENOSYS") == 0)
    err = ENOSYS;
  else {
    fprintf(stderr, "%s: errno %s: use EPERM or ENOSYS\n", argv[0], argv[2]);
    return 2;
  }
  int nrs[8];
  int count = 0;
  char* names = strdup(argv[1]);
  for (char *save = NULL, *name = strtok_r(names, ",", &save); name; name = strtok_r(NULL, ",", &save)) {
    const int nr = number_of(name);
    if (nr < 0) {
      fprintf(stderr, "%s: system call %s: not one this tool knows\n", argv[0], name);
      return 2;
    }
    if (count == 8) {
      fprintf(stderr, "%s: at most 8 system calls\n", argv[0]);
      return 2;
    }
    nrs[count++] = nr;
  }
  // Wrong architecture: killed. Each named call: ERRNO. Anything else: allowed.
  struct sock_filter filter[4 + 2 * 8 + 1];
  int n = 0;
  filter[n++] = (struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(struct seccomp_data, arch));
  filter[n++] = (struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, ARCH, 1, 0);
  filter[n++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS);
  filter[n++] = (struct sock_filter)BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(struct seccomp_data, nr));
  for (int i = 0; i < count; ++i) {
    filter[n++] = (struct sock_filter)BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, (unsigned)nrs[i], 0, 1);
    filter[n++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | (err & SECCOMP_RET_DATA));
  }
  filter[n++] = (struct sock_filter)BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
  struct sock_fprog prog = {.len = (unsigned short)n, .filter = filter};
  if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0 || prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, &prog) != 0) {
    perror("seccomp");
    return 1;
  }
  execvp(argv[3], argv + 3);
  fprintf(stderr, "%s: exec %s: %s\n", argv[0], argv[3], strerror(errno));
  return 127;
}
