/* The SDK loop of the load measurement (examples/load.rs): open, CHAI3D's
 * watchdog setting, forces on, then a spring (F = -k x, k = 200 N/m) at
 * the loop's full speed (as SDK applications spin: dhdGetPosition and
 * dhdSetForce never wait) for SECONDS of wall time.
 * Usage: load_loop SECONDS WATCHDOG (WATCHDOG: dhdSetWatchdog's value in
 * units of 125 us; 255 is CHAI3D's, 31.875 ms). Prints the iterations and
 * the failed calls; exit 0 (PASS) when every call succeeded. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "dhdc.h"

static double wall_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    double seconds = argc > 1 ? atof(argv[1]) : 10.0;
    int watchdog = argc > 2 ? atoi(argv[2]) : 255;
    if (dhdOpen() < 0) {
        printf("FAIL: dhdOpen: %s\n", dhdErrorGetLastStr());
        return 1;
    }
    if (watchdog > 0 && dhdSetWatchdog((unsigned char)watchdog, -1) < 0) {
        printf("FAIL: dhdSetWatchdog: %s\n", dhdErrorGetLastStr());
        return 1;
    }
    if (dhdEnableForce(DHD_ON, -1) < 0) {
        printf("FAIL: dhdEnableForce: %s\n", dhdErrorGetLastStr());
        return 1;
    }
    long n = 0, failed = 0;
    double x, y, z, t0 = wall_s(), d0 = dhdGetTime();
    while (wall_s() - t0 < seconds) {
        if (dhdGetPosition(&x, &y, &z, -1) < 0) failed++;
        if (dhdSetForce(-200.0 * x, -200.0 * y, -200.0 * z, -1) < 0) failed++;
        n++;
    }
    double wall = wall_s() - t0, dev = dhdGetTime() - d0;
    printf("loop: %ld iterations in %.2f s wall (%.0f Hz), %.2f s device time, %ld failed calls, com %.3f kHz\n", n,
           wall, n / wall, dev, failed, dhdGetComFreq(-1));
    dhdEnableForce(DHD_OFF, -1);
    if (dhdClose(-1) < 0) {
        printf("FAIL: dhdClose: %s\n", dhdErrorGetLastStr());
        return 1;
    }
    printf(failed == 0 ? "PASS\n" : "FAILED\n");
    return failed == 0 ? 0 : 1;
}
