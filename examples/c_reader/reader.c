/*
 * A third-party reader of a tomsweep campaign: plain C and Cyclone DDS, types
 * from idl/tomsweep.idl compiled with idlc, no tomsweep library. It follows
 * the reader recipe of docs/topics.md and prints every sample of the six
 * topics as one JSON line {"topic": ..., <fields>}.
 *
 *   export CYCLONEDDS_URI=file://$PWD/deploy/cyclonedds-local.xml
 *   tomsweep_c_reader DOMAIN SECONDS
 *
 * It stops after SECONDS, or 2 s after a Campaign sample says done/failed/
 * stopped. Dataset chunks print their size and their bytes in hex.
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dds/dds.h"
#include "tomsweep.h"

static volatile sig_atomic_t stop_requested = 0;
static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

/* ---- a tiny JSON line writer ---- */

static int first_field;

static void json_string(const char *s) {
  putchar('"');
  for (; s && *s; ++s) {
    const unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\') {
      putchar('\\');
      putchar(c);
    } else if (c < 0x20) {
      printf("\\u%04x", c);
    } else {
      putchar(c);
    }
  }
  putchar('"');
}

static void key(const char *k) {
  if (!first_field) putchar(',');
  first_field = 0;
  json_string(k);
  putchar(':');
}

static void begin(const char *topic) {
  first_field = 1;
  putchar('{');
  key("topic");
  json_string(topic);
}

static void end(void) {
  puts("}");
  fflush(stdout);
}

static void f_str(const char *k, const char *v) {
  key(k);
  json_string(v);
}
static void f_u64(const char *k, unsigned long long v) {
  key(k);
  printf("%llu", v);
}
static void f_i64(const char *k, long long v) {
  key(k);
  printf("%lld", v);
}
static void f_f64(const char *k, double v) {
  key(k);
  if (isfinite(v))
    printf("%.17g", v);
  else
    fputs("null", stdout); /* NaN: unknown */
}
static void f_bool(const char *k, bool v) {
  key(k);
  fputs(v ? "true" : "false", stdout);
}

/* ---- one printer per topic ---- */

static bool campaign_over = false;

static void print_campaign(const tomsweep_Campaign *m) {
  begin("tomsweep/Campaign");
  f_str("campaign_id", m->campaign_id);
  f_str("name", m->name);
  f_str("spec_hash", m->spec_hash);
  f_str("spec_json", m->spec_json);
  f_u64("jobs_total", m->jobs_total);
  f_u64("jobs_pending", m->jobs_pending);
  f_u64("jobs_assigned", m->jobs_assigned);
  f_u64("jobs_running", m->jobs_running);
  f_u64("jobs_done", m->jobs_done);
  f_u64("jobs_failed", m->jobs_failed);
  f_u64("results_duplicate", m->results_duplicate);
  f_u64("results_rejected", m->results_rejected);
  f_i64("state", m->state);
  f_str("coordinator", m->coordinator);
  f_i64("started_unix_ms", m->started_unix_ms);
  end();
  if (m->state != tomsweep_CAMPAIGN_RUNNING) campaign_over = true;
}

static void print_job(const tomsweep_Job *m) {
  begin("tomsweep/Job");
  f_str("job_id", m->job_id);
  f_str("campaign_id", m->campaign_id);
  f_i64("kind", m->kind);
  f_str("descriptor_json", m->descriptor_json);
  f_i64("state", m->state);
  f_u64("attempt", m->attempt);
  f_str("worker_id", m->worker_id);
  f_u64("lease_seconds", m->lease_seconds);
  end();
}

static void print_worker(const tomsweep_Worker *m) {
  begin("tomsweep/Worker");
  f_str("worker_id", m->worker_id);
  f_str("host", m->host);
  f_i64("pid", m->pid);
  key("roles");
  putchar('[');
  for (uint32_t i = 0; i < m->roles._length; ++i) printf(i ? ",%d" : "%d", (int)m->roles._buffer[i]);
  putchar(']');
  f_u64("total_slots", m->total_slots);
  f_u64("free_slots", m->free_slots);
  f_str("campaign_id", m->campaign_id);
  f_u64("domain_id", m->domain_id);
  key("running_job_ids");
  putchar('[');
  for (uint32_t i = 0; i < m->running_job_ids._length; ++i) {
    if (i) putchar(',');
    json_string(m->running_job_ids._buffer[i]);
  }
  putchar(']');
  f_str("version", m->version);
  end();
}

static void print_progress(const tomsweep_Progress *m) {
  begin("tomsweep/Progress");
  f_str("job_id", m->job_id);
  f_u64("attempt", m->attempt);
  f_str("worker_id", m->worker_id);
  f_str("campaign_id", m->campaign_id);
  f_u64("epoch", m->epoch);
  f_u64("total_epochs", m->total_epochs);
  f_u64("step", m->step);
  f_u64("total_steps", m->total_steps);
  f_f64("loss", m->loss);
  f_f64("accuracy", m->accuracy);
  f_f64("eta_seconds", m->eta_seconds);
  f_str("message", m->message);
  end();
}

static void print_result(const tomsweep_Result *m) {
  begin("tomsweep/Result");
  f_str("job_id", m->job_id);
  f_u64("attempt", m->attempt);
  f_str("worker_id", m->worker_id);
  f_str("campaign_id", m->campaign_id);
  f_bool("ok", m->ok);
  f_str("payload_json", m->payload_json);
  f_str("error", m->error);
  f_str("dataset_id", m->dataset_id);
  f_f64("run_seconds", m->run_seconds);
  end();
}

static void print_dataset(const tomsweep_Dataset *m) {
  begin("tomsweep/Dataset");
  f_str("dataset_id", m->dataset_id);
  f_u64("chunk_index", m->chunk_index);
  f_str("campaign_id", m->campaign_id);
  f_u64("total_chunks", m->total_chunks);
  f_u64("total_bytes", m->total_bytes);
  f_str("content_hash", m->content_hash);
  f_u64("chunk_size", m->chunk._length);
  key("chunk_hex");
  putchar('"');
  for (uint32_t i = 0; i < m->chunk._length; ++i) printf("%02x", m->chunk._buffer[i]);
  putchar('"');
  end();
}

/* ---- subscriptions, with the QoS docs/topics.md asks a reader for ---- */

struct sub {
  const dds_topic_descriptor_t *desc;
  const char *name;
  void (*print)(const void *sample);
  dds_entity_t reader;
};

static void qos_for(const char *name, dds_qos_t *q) {
  if (strcmp(name, "tomsweep/Progress") == 0) {
    /* Progress is best-effort: a reliable reader would match no writer. */
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
    return;
  }
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  if (strcmp(name, "tomsweep/Result") == 0) {
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  } else if (strcmp(name, "tomsweep/Dataset") == 0) {
    dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  } else {
    /* Campaign, Job, Worker: the latest sample of every instance, including
       those written before this reader joined. */
    dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
    /* Worker writers offer a liveliness lease; infinite accepts any. */
    dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  }
}

#define PRINTER(T, f) \
  static void f##_any(const void *s) { f((const T *)s); }
PRINTER(tomsweep_Campaign, print_campaign)
PRINTER(tomsweep_Job, print_job)
PRINTER(tomsweep_Worker, print_worker)
PRINTER(tomsweep_Progress, print_progress)
PRINTER(tomsweep_Result, print_result)
PRINTER(tomsweep_Dataset, print_dataset)

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s DOMAIN SECONDS\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)strtoul(argv[1], NULL, 10);
  const double seconds = strtod(argv[2], NULL);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  struct sub subs[] = {
      {&tomsweep_Campaign_desc, "tomsweep/Campaign", print_campaign_any, 0},
      {&tomsweep_Job_desc, "tomsweep/Job", print_job_any, 0},
      {&tomsweep_Worker_desc, "tomsweep/Worker", print_worker_any, 0},
      {&tomsweep_Progress_desc, "tomsweep/Progress", print_progress_any, 0},
      {&tomsweep_Result_desc, "tomsweep/Result", print_result_any, 0},
      {&tomsweep_Dataset_desc, "tomsweep/Dataset", print_dataset_any, 0},
  };
  const size_t n = sizeof subs / sizeof subs[0];

  /* Domain and configuration: CYCLONEDDS_URI; partition: none (default). */
  const dds_entity_t pp = dds_create_participant(domain, NULL, NULL);
  if (pp < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(pp));
    return 1;
  }
  const dds_entity_t ws = dds_create_waitset(pp);
  for (size_t i = 0; i < n; ++i) {
    const dds_entity_t t = dds_create_topic(pp, subs[i].desc, subs[i].name, NULL, NULL);
    dds_qos_t *q = dds_create_qos();
    qos_for(subs[i].name, q);
    subs[i].reader = dds_create_reader(pp, t, q, NULL);
    dds_delete_qos(q);
    if (t < 0 || subs[i].reader < 0) {
      fprintf(stderr, "cannot subscribe to %s\n", subs[i].name);
      dds_delete(pp);
      return 1;
    }
    dds_waitset_attach(ws, dds_create_readcondition(subs[i].reader, DDS_ANY_STATE), 0);
  }

  const dds_time_t deadline = dds_time() + (dds_duration_t)(seconds * 1e9);
  dds_time_t over_at = 0;
  while (!stop_requested && dds_time() < deadline) {
    if (campaign_over && over_at == 0) over_at = dds_time() + DDS_SECS(2);
    if (over_at && dds_time() >= over_at) break;
    dds_waitset_wait(ws, NULL, 0, DDS_MSECS(200));
    for (size_t i = 0; i < n; ++i) {
      void *buf[16] = {NULL};
      dds_sample_info_t info[16];
      int32_t k;
      while ((k = dds_take(subs[i].reader, buf, info, 16, 16)) > 0) {
        for (int32_t j = 0; j < k; ++j)
          if (info[j].valid_data) subs[i].print(buf[j]);
        dds_return_loan(subs[i].reader, buf, k);
      }
    }
  }
  dds_delete(pp);
  return 0;
}
