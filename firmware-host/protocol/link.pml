/*
 * A model of the rig's link protocol (docs/protocol.md), checked with Spin by tests/protocol_model.
 * docs/protocol.md, "The checked model", says how each part maps onto the code; the constants marked "code"
 * are compared with the code's own by tests/protocol_model/constants_test.cpp.
 *
 * Processes: the host (the scanner's loop over geometries, drivers/scan/scanner.cpp, calling the protocol
 * client's Transact, drivers/client.cpp), the device (Firmware::HandleFrame, Execute and StepWatchdog,
 * firmware-host/firmware/firmware.cpp) and the clock (simulated time). Frames travel on two lanes each way
 * (in order, and a second for frames the link holds back, which later frames overtake); each frame sent may be
 * lost, corrupted (the CRC check turns it into a counted bad frame), duplicated or reordered, or wiped with
 * everything in flight by a reconnect.
 *
 * Properties:
 *   - a request is executed at most once (assert in the device);
 *   - a response is only taken for the request it answers, and every sample the host accepts reaches the
 *     store exactly once; every geometry ends stored or failed (asserts in the host);
 *   - no deadlock (Spin's invalid end states);
 *   - the rig parks when the host has been silent longer than the watchdog (ltl parks, under weak fairness).
 * Three mutants must fail, which tests/protocol_model/spin_check.sh requires: built with -DNO_REPLAY_CACHE
 * the device executes every request it receives, and a retry is executed twice; with -DHOST_IGNORES_SEQ the
 * host takes the first response that comes, a stale one included; with -DNO_WATCHDOG a host that falls
 * silent leaves the arms where they are.
 */

#define REPLAY_SLOTS 8      /* code: Firmware::kReplaySlots */
#define ATTEMPTS 6          /* code: ClientOptions{}.attempts, first try and retries of one request */
#define SCAN_ATTEMPTS 3     /* code: ScanOptions{}.attempts, per geometry */
#define SEQ_SPACE 65536     /* code: FrameHeader::seq is 16 bits */

/* Bounds of the model, not of the code (each may be set with -D). */
#ifndef GEOMETRIES
#define GEOMETRIES 2        /* samples of the modelled scan */
#endif
#ifndef MODEL_SCAN_ATTEMPTS
#define MODEL_SCAN_ATTEMPTS SCAN_ATTEMPTS
#endif
#ifndef MODEL_ATTEMPTS
#define MODEL_ATTEMPTS ATTEMPTS
#endif
#ifndef LANE_CAP
#define LANE_CAP 2          /* frames in flight in order, each way */
#endif
#define LATE_CAP 1          /* frames held back, each way */
#ifndef MAX_FAULTS
#define MAX_FAULTS 2        /* link faults (loss, corruption, duplication) in one run */
#endif
#ifndef MAX_RECONNECTS
#define MAX_RECONNECTS 1
#endif
#define FIRST_SEQ 65534     /* the run crosses the wrap of the sequence number */
#define WATCHDOG_TICKS 2    /* clock ticks of host silence before the watchdog fires */
#define MAX_REQUESTS 16     /* > GEOMETRIES * SCAN_ATTEMPTS * 2 requests of the host */

#ifdef HOST_IGNORES_SEQ
#define SEQ_MATCHES(a, b) true
#else
#define SEQ_MATCHES(a, b) (a == b)
#endif

mtype = { REQ, RESP, BAD };
mtype = { MOVE, MEASURE };                    /* request kinds */
mtype = { OK, BUSY };                         /* results */
mtype = { IDLE, MOVING, STOPPING, PARKING, PARKED, PARK_BLOCKED };  /* device motion states */

/* frame: kind of frame, seq, request key (kind and geometry: stands for type, payload and CRC), ghost id of
 * the host request it belongs to (never read by the device's logic), result */
chan to_dev[2] = [LANE_CAP] of { mtype, int, byte, byte, mtype };   /* [1]: only LATE_CAP used */
chan to_host[2] = [LANE_CAP] of { mtype, int, byte, byte, mtype };

byte faults = 0;
byte reconnects = 0;
byte executed[MAX_REQUESTS];  /* times the device executed host request r */
byte stored[GEOMETRIES];      /* samples in the store per geometry */
byte failed[GEOMETRIES];      /* failure records per geometry */
mtype motion = IDLE;
byte silent = 0;              /* clock ticks since the device last received a good frame */
bool fired = false;           /* the watchdog fired and no good frame has come since */
bool host_silent = false;     /* the host sends nothing: gone, killed, or its link down */

/* One frame onto the link: lane a in order, lane b the frames the link holds back (a frame on b is taken
 * out of order, overtaken by those sent after it). Every fault (loss, corruption, duplication, reordering)
 * counts against MAX_FAULTS; a full lane drops the frame (lost, not counted). */
inline send(a, b, f, s, k, r, res) {
  if
  :: nfull(a) -> a!f(s, k, r, res)
  :: full(a) -> skip                                                   /* lost */
  :: faults < MAX_FAULTS -> faults++                                   /* lost */
  :: faults < MAX_FAULTS && nfull(a) -> faults++; a!BAD(0, 0, 0, OK)    /* corrupted */
  :: faults < MAX_FAULTS && nfull(a) && len(b) < LATE_CAP ->                     /* duplicated, the copy late */
     faults++; a!f(s, k, r, res); b!f(s, k, r, res)
  :: faults < MAX_FAULTS && len(b) < LATE_CAP -> faults++; b!f(s, k, r, res)  /* reordered */
  fi
}

/* A reconnect: the transport is closed and opened again; whatever was in flight is gone. */
inline wipe() {
  atomic {
    do
    :: to_dev[0]?_, _, _, _, _
    :: to_dev[1]?_, _, _, _, _
    :: to_host[0]?_, _, _, _, _
    :: to_host[1]?_, _, _, _, _
    :: empty(to_dev[0]) && empty(to_dev[1]) && empty(to_host[0]) && empty(to_host[1]) -> break
    od
  }
}

proctype Host() {
  int seq = FIRST_SEQ;
  int my_seq, rs;
  byte r = 0, g = 0, key, rk, rr, attempt, scan_attempt;
  mtype f, res, kind;
  bool got, ok, killed = false;

  do
  :: g < GEOMETRIES && !killed -> killed = true; goto done  /* kill -9 of the host, once */
  :: g < GEOMETRIES ->
     scan_attempt = 0;
     do
     :: scan_attempt < MODEL_SCAN_ATTEMPTS && stored[g] == 0 ->
        scan_attempt++;
        /* MoveTo, wait for the motion to end (the MotionDone event and the status polls that back it up,
         * abstracted as reading the device's state), then Measure. */
        kind = MOVE;
        do
        :: true ->
           /* Transact: a new seq; the same frame on every attempt. */
           r++;
           my_seq = seq;
           seq = (seq + 1) % SEQ_SPACE;
           key = (kind == MOVE -> 0 : GEOMETRIES) + g;
           got = false;
           attempt = 0;
           do
           :: attempt < MODEL_ATTEMPTS && !got ->
              attempt++;
              if
              :: reconnects < MAX_RECONNECTS ->
                 /* The transport dropped (a cable pulled, a USB reset): whatever was in flight is gone,
                  * and the host says nothing until it is back, perhaps for longer than the watchdog. */
                 reconnects++;
                 wipe();
                 host_silent = true;
                 host_silent = false
              :: true -> skip
              fi;
              send(to_dev[0], to_dev[1], REQ, my_seq, key, r, OK);
              /* Pump: take frames until the answer to my_seq, or time out (at any moment: a late answer
               * arrives as a stale one later). */
              do
              :: atomic {
                   to_host[0]?f, rs, rk, rr, res;
                   if
                   :: f == RESP && SEQ_MATCHES(rs, my_seq) ->
                      assert(rr == r && rk == key);  /* the answer to this request and no other */
                      got = true
                   :: else -> res = OK              /* bad frame, or a stale answer to an earlier seq */
                   fi;
                   f = BAD; rs = 0; rk = 0; rr = 0
                 };
                 if
                 :: got -> break
                 :: else -> skip
                 fi
              :: atomic {
                   to_host[1]?f, rs, rk, rr, res;
                   if
                   :: f == RESP && SEQ_MATCHES(rs, my_seq) ->
                      assert(rr == r && rk == key);
                      got = true
                   :: else -> res = OK
                   fi;
                   f = BAD; rs = 0; rk = 0; rr = 0
                 };
                 if
                 :: got -> break
                 :: else -> skip
                 fi
              :: break                             /* timeout */
              od
           :: else -> break
           od;
           ok = got && res == OK;
           if
           :: ok && kind == MOVE ->
              (motion != MOVING);                  /* MotionDone */
              kind = MEASURE
           :: ok && kind == MEASURE ->
              stored[g]++;                         /* SampleStore::AddSample */
              assert(stored[g] == 1);
              break
           :: else -> break                        /* failed attempt: the scanner recovers and retries */
           fi
        od
     :: else -> break
     od;
     if
     :: stored[g] == 0 -> failed[g]++             /* SampleStore::AddFailure */
     :: else -> skip
     fi;
     assert(stored[g] + failed[g] == 1);
     g++
  :: else -> break
  od;
done:
  host_silent = true             /* the scan has ended, or the host was killed */
}

proctype Device() {
  int s;
  byte k, r, i, next = 0;
  mtype f, x, res;
  bool hit;
  int cache_seq[REPLAY_SLOTS];
  byte cache_key[REPLAY_SLOTS];
  byte cache_r[REPLAY_SLOTS];
  mtype cache_res[REPLAY_SLOTS];
  bool cache_valid[REPLAY_SLOTS];

end_loop:
  do
  :: to_dev[0]?f, s, k, r, x -> goto handle
  :: to_dev[1]?f, s, k, r, x -> goto handle
  /* Step: motion comes to an end; after the watchdog, the axes come to rest and the arms park. */
  :: atomic { motion == MOVING -> motion = IDLE }
  :: atomic { motion == STOPPING -> motion = PARKING }
  :: atomic { motion == PARKING -> if :: motion = PARKED :: motion = PARK_BLOCKED fi }
  /* StepWatchdog */
#ifndef NO_WATCHDOG
  :: atomic {
       silent >= WATCHDOG_TICKS && !fired ->
       fired = true;
       if
       :: motion == MOVING -> motion = STOPPING
       :: motion == IDLE -> motion = PARKING
       :: else -> skip                           /* already stopping, parking or parked */
       fi
     }
#endif
  od;

handle:
  atomic {
    if
    :: f == BAD -> skip                           /* counted in rx_errors; resets nothing */
    :: f == REQ ->
       silent = 0;                                /* a good frame: the host is alive */
       fired = false;
       hit = false;
#ifndef NO_REPLAY_CACHE
       i = 0;
       do
       :: i < REPLAY_SLOTS ->
          if
          :: cache_valid[i] && cache_seq[i] == s && cache_key[i] == k ->
             hit = true;
             send(to_host[0], to_host[1], RESP, s, k, cache_r[i], cache_res[i]);  /* the stored bytes again */
             break
          :: else -> i++
          fi
       :: else -> break
       od;
#endif
       if
       :: !hit ->
          executed[r]++;
          assert(executed[r] <= 1);              /* at most once */
          if
          :: k < GEOMETRIES ->                   /* MoveTo: accepted unless an earlier motion is under way */
             if
             :: motion == IDLE || motion == PARKED || motion == PARK_BLOCKED -> motion = MOVING; res = OK
             :: else -> res = BUSY
             fi
          :: else ->                             /* Measure: only at rest */
             if
             :: motion == IDLE -> res = OK
             :: else -> res = BUSY
             fi
          fi;
          cache_valid[next] = true;
          cache_seq[next] = s;
          cache_key[next] = k;
          cache_r[next] = r;
          cache_res[next] = res;
          next = (next + 1) % REPLAY_SLOTS;
          send(to_host[0], to_host[1], RESP, s, k, r, res)
       :: else -> skip
       fi
    fi;
    f = BAD; s = 0; k = 0; r = 0; x = OK; i = 0; hit = false; res = OK
  };
  goto end_loop
}

/* Simulated time, as far as the watchdog can see it. While the host works it sends at least every
 * response timeout (200 ms) and pings when idle, far within the watchdog (5 s): no silence of the host in
 * normal operation can reach the watchdog, so the clock only runs while the host is silent. */
proctype Clock() {
end_tick:
  do
  :: atomic { host_silent && silent < WATCHDOG_TICKS -> silent++ }
  od
}

init {
  atomic {
    run Host();
    run Device();
    run Clock()
  }
}

/* The rig parks when the host has been silent longer than the watchdog: from a moment of that much
 * silence, the arms end parked or the park is refused as blocked, unless a good frame arrives first. */
ltl parks { [] ((silent >= WATCHDOG_TICKS) -> <> (motion == PARKED || motion == PARK_BLOCKED || silent == 0)) }
