/* The GP block's thread pool: appended to c/gp_block.c for in-process builds (native/
   gp_block.py), after the block's job_t, take_pairs, n_threads and P_. Generated C does not
   include it (it stays serial, libc and libm only). */
#include <pthread.h>
/* A small pool of worker threads, kept between calls (starting threads per call cost ~20% of
   a J + gradient evaluation). Waiting spins a little before it sleeps: the block is called
   twice per horizon step, and waking a sleeping thread takes longer than the gap between
   calls. A forked child has none of the workers: pthread_atfork resets the pool there, and
   the child starts its own on its first threaded call. */
#define MAX_THREADS 64
#define SPINS 20000
#if defined(__x86_64__) || defined(__i386__)
#define PAUSE() __builtin_ia32_pause()
#else
#define PAUSE() ((void)0)
#endif
static pthread_mutex_t pool_mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t pool_go = PTHREAD_COND_INITIALIZER, pool_done = PTHREAD_COND_INITIALIZER;
static int pool_size, pool_active, pool_atfork, pool_busy;  /* pool_busy: atomic */
static unsigned long pool_gen;  /* atomic; bumped for every job */
static job_t* pool_job;

typedef struct { int id; unsigned long gen; } worker_t;
static worker_t pool_ids[MAX_THREADS];

static void* pool_worker(void* arg) {
  const int id = ((worker_t*)arg)->id;
  unsigned long seen = ((worker_t*)arg)->gen, g;
  for (;;) {
    for (int i = 0; (g = __atomic_load_n(&pool_gen, __ATOMIC_ACQUIRE)) == seen && i < SPINS;
         ++i)
      PAUSE();
    if (g == seen) {
      pthread_mutex_lock(&pool_mu);
      while ((g = __atomic_load_n(&pool_gen, __ATOMIC_ACQUIRE)) == seen)
        pthread_cond_wait(&pool_go, &pool_mu);
      pthread_mutex_unlock(&pool_mu);
    }
    seen = g;
    if (id < pool_active) take_pairs(pool_job);
    if (__atomic_sub_fetch(&pool_busy, 1, __ATOMIC_ACQ_REL) == 0) {
      pthread_mutex_lock(&pool_mu);
      pthread_cond_signal(&pool_done);
      pthread_mutex_unlock(&pool_mu);
    }
  }
  return 0;
}

static void pool_after_fork(void) {  /* in the child: only the forking thread exists */
  pthread_mutex_init(&pool_mu, 0);
  pthread_cond_init(&pool_go, 0);
  pthread_cond_init(&pool_done, 0);
  pool_size = pool_busy = 0;
}

static void run_pairs(job_t* j) {
  int want = (n_threads < P_ ? n_threads : P_) - 1;  /* workers besides the caller */
  if (want > MAX_THREADS) want = MAX_THREADS;
  if (want <= 0) {
    take_pairs(j);
    return;
  }
  pthread_mutex_lock(&pool_mu);
  if (!pool_atfork) pool_atfork = pthread_atfork(0, 0, pool_after_fork) == 0;
  while (pool_size < want) {  /* a worker that cannot start leaves its pairs to the others */
    pthread_t t;
    pool_ids[pool_size] = (worker_t){pool_size, pool_gen};
    if (pthread_create(&t, 0, pool_worker, pool_ids + pool_size) != 0) break;
    pthread_detach(t);
    ++pool_size;
  }
  pool_job = j;
  pool_active = want;
  __atomic_store_n(&pool_busy, pool_size, __ATOMIC_RELAXED);
  __atomic_add_fetch(&pool_gen, 1, __ATOMIC_RELEASE);  /* publishes job, active, busy */
  pthread_cond_broadcast(&pool_go);
  pthread_mutex_unlock(&pool_mu);
  take_pairs(j);
  for (int i = 0; __atomic_load_n(&pool_busy, __ATOMIC_ACQUIRE) > 0 && i < SPINS; ++i) PAUSE();
  pthread_mutex_lock(&pool_mu);
  while (__atomic_load_n(&pool_busy, __ATOMIC_ACQUIRE) > 0)
    pthread_cond_wait(&pool_done, &pool_mu);
  pthread_mutex_unlock(&pool_mu);
}
