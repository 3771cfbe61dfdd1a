/* Core-to-core latency: two threads pinned to CPUs 0 and 1 bounce a cache line (issue 12,
   docs/performance.md "The host's two CPUs"). One-way latency = half the round trip.

       gcc -O2 -pthread benchmarks/c2c_latency.c -o /tmp/c2c_latency && /tmp/c2c_latency            */
#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <time.h>

#define ROUNDS 2000000L
static _Atomic long flag __attribute__((aligned(64)));

static void pin(int cpu) {
    cpu_set_t s;
    CPU_ZERO(&s);
    CPU_SET(cpu, &s);
    pthread_setaffinity_np(pthread_self(), sizeof s, &s);
}

static void *partner(void *arg) {
    (void)arg;
    pin(1);
    for (long i = 0; i < ROUNDS; i++) {
        while (atomic_load_explicit(&flag, memory_order_acquire) != 2 * i + 1) {}
        atomic_store_explicit(&flag, 2 * i + 2, memory_order_release);
    }
    return 0;
}

int main(void) {
    pthread_t t;
    struct timespec a, b;
    pin(0);
    pthread_create(&t, 0, partner, 0);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long i = 0; i < ROUNDS; i++) {
        atomic_store_explicit(&flag, 2 * i + 1, memory_order_release);
        while (atomic_load_explicit(&flag, memory_order_acquire) != 2 * i + 2) {}
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    pthread_join(t, 0);
    double ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / ROUNDS;
    printf("CPU 0 <-> CPU 1: round trip %.1f ns, one way %.1f ns\n", ns, ns / 2);
    return 0;
}
