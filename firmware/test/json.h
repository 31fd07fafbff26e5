/* A small JSON reader for the test vectors: a static pool of nodes, no allocation. */
#ifndef MPERL_TEST_JSON_H
#define MPERL_TEST_JSON_H

typedef enum { J_NULL, J_BOOL, J_NUM, J_STR, J_ARR, J_OBJ } jtype_t;

typedef struct {
    jtype_t type;
    const char *key; /* member name inside an object (not terminated), or 0 */
    int key_len;
    const char *str; /* string value (raw, escapes left as written) */
    int str_len;
    double num;
    int first; /* first child, -1 */
    int next;  /* next sibling, -1 */
} jnode_t;

extern jnode_t json_nodes[];

/* Parse text (kept alive by the caller); returns the root node or -1. */
int json_parse(const char *text);
int json_get(int obj, const char *key);
int json_is(int node, const char *s); /* a string equal to s */
/* Copy a string value into buf (terminated); returns its length or -1. */
int json_copy(int node, char *buf, int size);

#endif
