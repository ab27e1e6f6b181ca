// A file on a disk that hangs, for the tests: mounts a FUSE file system over the regular file
// MOUNTPOINT whose one file holds the bytes SOURCE had when it started, and whose reads wait
// (no answer at all, as from a hung disk) until SIGUSR1 lets them through; SIGUSR2 makes
// them wait again. stat and open are answered at once. Reads bypass the page cache
// (direct_io), so every read asks here. Prints "mounted" once the file is served; SIGTERM
// answers the waiting reads with EIO, unmounts and exits.
//   telerobot-test-stall-file MOUNTPOINT SOURCE
#define FUSE_USE_VERSION 34
#include <errno.h>
#include <fuse_lowlevel.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

struct pending {
  fuse_req_t req;
  size_t size;
  off_t off;
};

static char* content;
static size_t content_size;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int stalled = 1;
static struct pending waiting[1024];
static size_t waiting_count;
static struct fuse_session* session;
static const char* mountpoint;

static void reply_read(fuse_req_t req, size_t size, off_t off) {
  if (off < 0 || (size_t)off >= content_size) {
    fuse_reply_buf(req, NULL, 0);
    return;
  }
  size_t n = content_size - (size_t)off;
  if (n > size) n = size;
  fuse_reply_buf(req, content + off, n);
}

static void file_getattr(fuse_req_t req, fuse_ino_t ino, struct fuse_file_info* fi) {
  (void)fi;
  struct stat st;
  memset(&st, 0, sizeof st);
  st.st_ino = ino;
  st.st_mode = S_IFREG | 0644;
  st.st_nlink = 1;
  st.st_size = (off_t)content_size;
  fuse_reply_attr(req, &st, 0.0);
}

static void file_open(fuse_req_t req, fuse_ino_t ino, struct fuse_file_info* fi) {
  (void)ino;
  fi->direct_io = 1;
  fi->keep_cache = 0;
  fuse_reply_open(req, fi);
}

static void file_read(fuse_req_t req, fuse_ino_t ino, size_t size, off_t off, struct fuse_file_info* fi) {
  (void)ino;
  (void)fi;
  pthread_mutex_lock(&lock);
  if (stalled && waiting_count < sizeof waiting / sizeof waiting[0]) {
    waiting[waiting_count++] = (struct pending){req, size, off};
    pthread_mutex_unlock(&lock);
    return;  // answered when released
  }
  pthread_mutex_unlock(&lock);
  reply_read(req, size, off);
}

static void file_release(fuse_req_t req, fuse_ino_t ino, struct fuse_file_info* fi) {
  (void)ino;
  (void)fi;
  fuse_reply_err(req, 0);
}

static void file_flush(fuse_req_t req, fuse_ino_t ino, struct fuse_file_info* fi) {
  (void)ino;
  (void)fi;
  fuse_reply_err(req, 0);
}

static void release_waiting(int error) {
  pthread_mutex_lock(&lock);
  for (size_t i = 0; i < waiting_count; ++i) {
    if (error)
      fuse_reply_err(waiting[i].req, error);
    else
      reply_read(waiting[i].req, waiting[i].size, waiting[i].off);
  }
  waiting_count = 0;
  pthread_mutex_unlock(&lock);
}

static void* signals(void* arg) {
  sigset_t* set = arg;
  for (;;) {
    int sig = 0;
    if (sigwait(set, &sig) != 0) continue;
    if (sig == SIGUSR1) {
      pthread_mutex_lock(&lock);
      stalled = 0;
      pthread_mutex_unlock(&lock);
      release_waiting(0);
    } else if (sig == SIGUSR2) {
      pthread_mutex_lock(&lock);
      stalled = 1;
      pthread_mutex_unlock(&lock);
    } else {
      pthread_mutex_lock(&lock);
      stalled = 0;
      pthread_mutex_unlock(&lock);
      release_waiting(EIO);
      fuse_session_exit(session);
      // Wake the loop, blocked reading the device: a request to the mount does it.
      struct stat st;
      stat(mountpoint, &st);
      return NULL;
    }
  }
}

int main(int argc, char** argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s MOUNTPOINT SOURCE\n", argv[0]);
    return 2;
  }
  FILE* f = fopen(argv[2], "rb");
  if (f == NULL) {
    fprintf(stderr, "%s: %s\n", argv[2], strerror(errno));
    return 1;
  }
  fseek(f, 0, SEEK_END);
  content_size = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  content = malloc(content_size + 1);
  if (content == NULL || fread(content, 1, content_size, f) != content_size) {
    fprintf(stderr, "%s: cannot read it\n", argv[2]);
    return 1;
  }
  fclose(f);

  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGUSR1);
  sigaddset(&set, SIGUSR2);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, NULL);  // every thread: the signal thread takes them

  static const struct fuse_lowlevel_ops ops = {
      .getattr = file_getattr,
      .open = file_open,
      .read = file_read,
      .release = file_release,
      .flush = file_flush,
  };
  char* fuse_argv[] = {argv[0], NULL};
  struct fuse_args args = FUSE_ARGS_INIT(1, fuse_argv);
  mountpoint = argv[1];
  session = fuse_session_new(&args, &ops, sizeof ops, NULL);
  if (session == NULL) return 1;
  if (fuse_session_mount(session, argv[1]) != 0) {
    fprintf(stderr, "cannot mount over %s\n", argv[1]);
    return 1;
  }
  pthread_t thread;
  pthread_create(&thread, NULL, signals, &set);
  printf("mounted\n");
  fflush(stdout);
  struct fuse_loop_config config = {.clone_fd = 0, .max_idle_threads = 16};
  const int rc = fuse_session_loop_mt(session, &config);
  fuse_session_unmount(session);
  fuse_session_destroy(session);
  return rc < 0 ? 1 : 0;
}
