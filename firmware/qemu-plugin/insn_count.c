/*
 * Exact instruction counts for a region of firmware under qemu-system-arm (TCG plugin API v1, QEMU 7.2).
 *
 * Usage: -plugin ./libinsn_count.so,begin=0xADDR,end=0xADDR[,hist=FILE] -d plugin
 * Every executed guest instruction adds one to a counter; each time the instruction at `begin` runs, the counter
 * is snapshot; each time `end` runs, the difference is recorded. At exit the plugin prints one line per region
 * ("region N insns K") and a summary. Addresses are those of two #[inline(never)] marker functions, found with nm.
 * With `hist=FILE` it also writes, per guest address, how often the instruction there ran inside a region
 * ("0xADDR COUNT" lines): `footprint.py --profile` maps them to functions and source lines.
 *
 * Debian's qemu ships no qemu-plugin.h, so the few API symbols used are declared here.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);

void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *insn, enum qemu_plugin_op op, void *ptr,
                                                uint64_t imm);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn, qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);
void qemu_plugin_outs(const char *string);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

static uint64_t total;
static uint64_t begin_addr, end_addr, snapshot;
static int in_region;
static uint64_t *regions;
static size_t n_regions, cap_regions;
static const char *hist_path;

/* One counter per translated instruction address (inside regions only); a small open-addressing table. */
#define HIST_SLOTS (1u << 16)
static uint64_t hist_addr[HIST_SLOTS], hist_count[HIST_SLOTS];

static uint64_t *hist_slot(uint64_t va) {
    size_t h = (size_t)((va >> 1) * 0x9E3779B1u) & (HIST_SLOTS - 1);
    while (hist_addr[h] != 0 && hist_addr[h] != va + 1) h = (h + 1) & (HIST_SLOTS - 1);
    hist_addr[h] = va + 1;
    return &hist_count[h];
}

static void on_insn(unsigned int vcpu, void *u) {
    (void)vcpu;
    if (in_region) (*(uint64_t *)u)++;
}

static void on_begin(unsigned int vcpu, void *u) {
    (void)vcpu; (void)u;
    snapshot = total;
    in_region = 1;
}

static void on_end(unsigned int vcpu, void *u) {
    (void)vcpu; (void)u;
    if (!in_region) return;
    in_region = 0;
    if (n_regions == cap_regions) {
        cap_regions = cap_regions ? cap_regions * 2 : 1024;
        regions = realloc(regions, cap_regions * sizeof *regions);
    }
    regions[n_regions++] = total - snapshot;
}

static void tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb) {
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t va = qemu_plugin_insn_vaddr(insn);
        if (va == begin_addr) qemu_plugin_register_vcpu_insn_exec_cb(insn, on_begin, QEMU_PLUGIN_CB_NO_REGS, NULL);
        if (va == end_addr) qemu_plugin_register_vcpu_insn_exec_cb(insn, on_end, QEMU_PLUGIN_CB_NO_REGS, NULL);
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &total, 1);
        if (hist_path) qemu_plugin_register_vcpu_insn_exec_cb(insn, on_insn, QEMU_PLUGIN_CB_NO_REGS, hist_slot(va));
    }
}

static void at_exit(qemu_plugin_id_t id, void *u) {
    (void)id; (void)u;
    char line[128];
    for (size_t i = 0; i < n_regions; i++) {
        snprintf(line, sizeof line, "insn_count region %zu insns %llu\n", i, (unsigned long long)regions[i]);
        qemu_plugin_outs(line);
    }
    snprintf(line, sizeof line, "insn_count total %llu regions %zu\n", (unsigned long long)total, n_regions);
    qemu_plugin_outs(line);
    if (hist_path) {
        FILE *f = fopen(hist_path, "w");
        if (!f) return;
        for (size_t h = 0; h < HIST_SLOTS; h++)
            if (hist_addr[h] && hist_count[h])
                fprintf(f, "0x%llx %llu\n", (unsigned long long)(hist_addr[h] - 1), (unsigned long long)hist_count[h]);
        fclose(f);
    }
}

int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv) {
    (void)info;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "arg=", 4) == 0) a += 4;
        if (strncmp(a, "begin=", 6) == 0) begin_addr = strtoull(a + 6, NULL, 0);
        else if (strncmp(a, "end=", 4) == 0) end_addr = strtoull(a + 4, NULL, 0);
        else if (strncmp(a, "hist=", 5) == 0) hist_path = strdup(a + 5);
    }
    /* Thumb: symbol addresses carry bit 0; instruction addresses do not. */
    begin_addr &= ~1ull;
    end_addr &= ~1ull;
    qemu_plugin_register_vcpu_tb_trans_cb(id, tb_trans);
    qemu_plugin_register_atexit_cb(id, at_exit, NULL);
    return 0;
}
