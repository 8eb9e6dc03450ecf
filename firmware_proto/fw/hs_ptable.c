/* hilstation firmware: the parameter table. See hs_ptable.h and PROTOCOL.md 5.1, 5.3. */
#include "hs_ptable.h"

#include "hs_messages.h"
#include "hs_schema.h"

/* A change mask must hold every index. */
typedef char hs_ptable_mask_fits[(HS_PARAM_COUNT <= 64u) ? 1 : -1];

static bool hs_persistent(unsigned i)
{
    return (hs_param_specs[i].flags & HS_PARAM_FLAG_PERSIST) != 0u;
}

void hs_ptable_init(hs_ptable_t *t)
{
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        t->active[i] = hs_param_specs[i].default_bits;
        t->flash[i] = hs_param_specs[i].default_bits;
        t->staged[i] = 0u;
    }
    t->staged_mask = 0u;
    t->generation = 0u;
    t->txn_id = 0u;
    t->has_last_commit = false;
    t->last_commit_id = 0u;
    t->last_commit_count = 0u;
    t->last_commit_crc = 0u;
}

int hs_ptable_index(uint16_t id)
{
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if (hs_param_specs[i].id == id) {
            return (int)i;
        }
    }
    return -1;
}

bool hs_ptable_load_entry(hs_ptable_t *t, uint16_t id, uint32_t bits)
{
    int i = hs_ptable_index(id);
    /* unknown ids are ignored, out-of-range values keep their default (PROTOCOL.md 5.4) */
    if (i < 0 || !hs_persistent((unsigned)i) || !hs_param_in_range(&hs_param_specs[i], bits)) {
        return false;
    }
    t->active[i] = bits;
    t->flash[i] = bits;
    return true;
}

bool hs_ptable_txn_open(const hs_ptable_t *t)
{
    return t->txn_id != 0u;
}

bool hs_ptable_dirty(const hs_ptable_t *t)
{
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if (hs_persistent(i) && t->active[i] != t->flash[i]) {
            return true;
        }
    }
    return false;
}

uint8_t hs_ptable_value_flags(const hs_ptable_t *t, unsigned index)
{
    uint8_t flags = 0u;
    if (index >= HS_PARAM_COUNT) {
        return 0u;
    }
    if ((t->staged_mask & ((hs_param_mask_t)1u << index)) != 0u && t->staged[index] != t->active[index]) {
        flags |= HS_VALUE_FLAG_STAGED;
    }
    if (t->active[index] != t->flash[index]) {
        flags |= HS_VALUE_FLAG_NOT_FLASH;
    }
    return flags;
}

uint32_t hs_ptable_staged_crc(const hs_ptable_t *t)
{
    uint32_t crc = 0u;
    unsigned i;
    /* ascending by id because hs_param_specs is; a parameter staged twice holds only its last value */
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if ((t->staged_mask & ((hs_param_mask_t)1u << i)) != 0u) {
            crc = hs_staged_crc_add(crc, hs_param_specs[i].id, hs_param_specs[i].type, t->staged[i]);
        }
    }
    return crc;
}

uint8_t hs_ptable_staged_count(const hs_ptable_t *t)
{
    uint8_t n = 0u;
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if ((t->staged_mask & ((hs_param_mask_t)1u << i)) != 0u) {
            ++n;
        }
    }
    return n;
}

/* Applies values[i] for every i in mask; one generation step if anything actually changed. */
static hs_param_mask_t hs_apply(hs_ptable_t *t, hs_param_mask_t mask, const uint32_t *values)
{
    hs_param_mask_t changed = 0u;
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if ((mask & ((hs_param_mask_t)1u << i)) != 0u && t->active[i] != values[i]) {
            t->active[i] = values[i];
            changed |= ((hs_param_mask_t)1u << i);
        }
    }
    if (changed != 0u) {
        t->generation = (uint16_t)(t->generation + 1u);
    }
    return changed;
}

hs_set_outcome_t hs_ptable_set(hs_ptable_t *t, uint16_t id, uint8_t type, uint32_t bits)
{
    hs_set_outcome_t o = {0u, 0u, 0u, false, 0u};
    int idx = hs_ptable_index(id);
    const hs_param_spec_t *spec;
    unsigned i;
    uint32_t one[HS_PARAM_COUNT];

    if (idx < 0) {
        o.result = HS_RESULT_CODE_UNKNOWN_PARAM;
        return o;
    }
    i = (unsigned)idx;
    spec = &hs_param_specs[i];
    o.param_type = spec->type;
    /* a refusal reports the value in effect: the staged one if this parameter is staged */
    o.value_bits = (t->staged_mask & ((hs_param_mask_t)1u << i)) != 0u ? t->staged[i] : t->active[i];
    if ((spec->flags & HS_PARAM_FLAG_READ_ONLY) != 0u) {
        o.result = HS_RESULT_CODE_READ_ONLY;
        return o;
    }
    if (type != spec->type) {
        o.result = HS_RESULT_CODE_WRONG_TYPE;
        return o;
    }
    if (!hs_param_in_range(spec, bits)) {
        o.result = HS_RESULT_CODE_OUT_OF_RANGE;
        return o;
    }
    o.result = HS_RESULT_CODE_OK;
    o.value_bits = bits;
    if (hs_ptable_txn_open(t)) {
        t->staged[i] = bits;
        t->staged_mask |= ((hs_param_mask_t)1u << i);
        o.staged = true;
        return o;
    }
    one[i] = bits;
    o.changed = hs_apply(t, ((hs_param_mask_t)1u << i), one);
    return o;
}

static hs_txn_outcome_t hs_txn(const hs_ptable_t *t, uint8_t result)
{
    hs_txn_outcome_t o;
    o.result = result;
    o.staged_count = hs_ptable_staged_count(t);
    o.staged_crc = hs_ptable_staged_crc(t);
    o.changed = 0u;
    return o;
}

hs_txn_outcome_t hs_ptable_begin(hs_ptable_t *t, uint16_t txn_id)
{
    if (txn_id == 0u) {
        return hs_txn(t, HS_RESULT_CODE_BAD_ARGUMENT);
    }
    if (hs_ptable_txn_open(t) && t->txn_id != txn_id) {
        return hs_txn(t, HS_RESULT_CODE_TRANSACTION_OPEN);
    }
    if (!hs_ptable_txn_open(t)) {
        t->txn_id = txn_id;
        t->staged_mask = 0u;
    }
    return hs_txn(t, HS_RESULT_CODE_OK); /* begin of the open id again: OK, staged set kept */
}

hs_txn_outcome_t hs_ptable_commit(hs_ptable_t *t, uint16_t txn_id, uint32_t host_crc)
{
    hs_txn_outcome_t o;
    if (t->has_last_commit && t->last_commit_id == txn_id && !hs_ptable_txn_open(t)) {
        /* the host retried a commit whose reply it lost: the same answer, nothing applied again */
        o.result = HS_RESULT_CODE_OK;
        o.staged_count = t->last_commit_count;
        o.staged_crc = t->last_commit_crc;
        o.changed = 0u;
        return o;
    }
    if (!hs_ptable_txn_open(t) || t->txn_id != txn_id) {
        return hs_txn(t, HS_RESULT_CODE_NO_TRANSACTION);
    }
    o = hs_txn(t, HS_RESULT_CODE_OK);
    if (o.staged_crc != host_crc) {
        o.result = HS_RESULT_CODE_CRC_MISMATCH; /* the transaction stays open */
        return o;
    }
    o.changed = hs_apply(t, t->staged_mask, t->staged);
    t->txn_id = 0u;
    t->staged_mask = 0u;
    t->has_last_commit = true;
    t->last_commit_id = txn_id;
    t->last_commit_count = o.staged_count;
    t->last_commit_crc = o.staged_crc;
    return o;
}

hs_txn_outcome_t hs_ptable_abort(hs_ptable_t *t, uint16_t txn_id)
{
    if (!hs_ptable_txn_open(t) || t->txn_id != txn_id) {
        return hs_txn(t, HS_RESULT_CODE_NO_TRANSACTION);
    }
    hs_ptable_abort_any(t);
    return hs_txn(t, HS_RESULT_CODE_OK);
}

void hs_ptable_abort_any(hs_ptable_t *t)
{
    t->txn_id = 0u;
    t->staged_mask = 0u;
}

hs_param_mask_t hs_ptable_load_defaults(hs_ptable_t *t)
{
    uint32_t defaults[HS_PARAM_COUNT];
    hs_param_mask_t mask = 0u;
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        defaults[i] = hs_param_specs[i].default_bits;
        if (hs_persistent(i)) {
            mask |= ((hs_param_mask_t)1u << i);
        }
    }
    return hs_apply(t, mask, defaults);
}

void hs_ptable_saved(hs_ptable_t *t)
{
    unsigned i;
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if (hs_persistent(i)) {
            t->flash[i] = t->active[i];
        }
    }
}
