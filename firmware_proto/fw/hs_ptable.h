/*
 * hilstation firmware: the parameter table (PROTOCOL.md 5.1 and 5.3).
 *
 * Active values, the open transaction's staged values, what flash holds, the generation counter and
 * the result codes. Pure logic: no I/O, no clock. Indices are positions in hs_param_specs (ascending by
 * id), so iterating by index is iterating by id, which the staged-set CRC requires.
 */
#ifndef HS_PTABLE_H
#define HS_PTABLE_H

#include <stdbool.h>
#include <stdint.h>

#include "hs_params.h"

/* A change mask has one bit per table index. */
typedef uint64_t hs_param_mask_t;

/* PARAM_VALUE value_flags bits. */
#define HS_VALUE_FLAG_STAGED 1u      /* a different value is staged in the open transaction */
#define HS_VALUE_FLAG_NOT_FLASH 2u   /* the active value differs from flash */

typedef struct {
    uint32_t active[HS_PARAM_COUNT];
    uint32_t flash[HS_PARAM_COUNT]; /* what a boot would load (defaults where flash has nothing) */
    uint32_t staged[HS_PARAM_COUNT];
    hs_param_mask_t staged_mask;
    uint16_t generation; /* u16, wraps; +1 per applied change that altered a value */
    uint16_t txn_id;     /* 0: no transaction open */
    bool has_last_commit;
    uint16_t last_commit_id;
    uint8_t last_commit_count;
    uint32_t last_commit_crc;
} hs_ptable_t;

typedef struct {
    uint8_t result;           /* hs_result_code_t */
    uint8_t param_type;       /* the parameter's real type, 0 if unknown */
    uint32_t value_bits;      /* staged value if staged, else the active value */
    bool staged;
    hs_param_mask_t changed;  /* indices whose active value changed */
} hs_set_outcome_t;

typedef struct {
    uint8_t result;
    uint8_t staged_count; /* staged (after a commit: applied) parameters */
    uint32_t staged_crc;
    hs_param_mask_t changed;
} hs_txn_outcome_t;

/* Every value at its default, nothing staged, generation 0. */
void hs_ptable_init(hs_ptable_t *t);

/* Takes one entry read from flash at boot: ignored unless the id is known, persistent and in range.
 * True if taken. Call before anything else changes the table. */
bool hs_ptable_load_entry(hs_ptable_t *t, uint16_t id, uint32_t bits);

/* Table index of an id, or -1. */
int hs_ptable_index(uint16_t id);

bool hs_ptable_txn_open(const hs_ptable_t *t);
/* Active persistent values differ from flash. */
bool hs_ptable_dirty(const hs_ptable_t *t);
/* PARAM_VALUE value_flags of the parameter at index. */
uint8_t hs_ptable_value_flags(const hs_ptable_t *t, unsigned index);
/* CRC-32 of the staged set (PROTOCOL.md 5.3): 0 for the empty set. */
uint32_t hs_ptable_staged_crc(const hs_ptable_t *t);
uint8_t hs_ptable_staged_count(const hs_ptable_t *t);

hs_set_outcome_t hs_ptable_set(hs_ptable_t *t, uint16_t id, uint8_t type, uint32_t bits);
hs_txn_outcome_t hs_ptable_begin(hs_ptable_t *t, uint16_t txn_id);
hs_txn_outcome_t hs_ptable_commit(hs_ptable_t *t, uint16_t txn_id, uint32_t host_crc);
hs_txn_outcome_t hs_ptable_abort(hs_ptable_t *t, uint16_t txn_id);
/* The transaction timed out (the host is gone): discard it. */
void hs_ptable_abort_any(hs_ptable_t *t);
/* Persistent parameters back to their defaults (one generation step if any changed). */
hs_param_mask_t hs_ptable_load_defaults(hs_ptable_t *t);
/* The active persistent values are now what flash holds. */
void hs_ptable_saved(hs_ptable_t *t);

#endif /* HS_PTABLE_H */
