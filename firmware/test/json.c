#include "json.h"

#include <stdlib.h>
#include <string.h>

#define POOL 8192
jnode_t json_nodes[POOL];
static int used;
static const char *p;

static void skip(void)
{
    while (*p == ' ' || *p == '\n' || *p == '\r' || *p == '\t') {
        p++;
    }
}

static int value(void);

static int new_node(jtype_t t)
{
    jnode_t *n;
    if (used >= POOL) {
        return -1;
    }
    n = &json_nodes[used];
    memset(n, 0, sizeof *n);
    n->type = t;
    n->first = n->next = -1;
    return used++;
}

static int string(const char **s, int *len)
{
    if (*p != '"') {
        return -1;
    }
    *s = ++p;
    while (*p && *p != '"') {
        if (*p == '\\' && p[1]) {
            p++;
        }
        p++;
    }
    if (*p != '"') {
        return -1;
    }
    *len = (int)(p - *s);
    p++;
    return 0;
}

static int container(jtype_t t, char close)
{
    int self = new_node(t), last = -1;
    p++;
    skip();
    if (*p == close) {
        p++;
        return self;
    }
    for (;;) {
        const char *key = 0;
        int key_len = 0, child;
        skip();
        if (t == J_OBJ) {
            if (string(&key, &key_len) != 0) {
                return -1;
            }
            skip();
            if (*p++ != ':') {
                return -1;
            }
        }
        child = value();
        if (child < 0 || self < 0) {
            return -1;
        }
        json_nodes[child].key = key;
        json_nodes[child].key_len = key_len;
        if (last < 0) {
            json_nodes[self].first = child;
        } else {
            json_nodes[last].next = child;
        }
        last = child;
        skip();
        if (*p == ',') {
            p++;
            continue;
        }
        if (*p == close) {
            p++;
            return self;
        }
        return -1;
    }
}

static int value(void)
{
    int n;
    skip();
    if (*p == '{') {
        return container(J_OBJ, '}');
    }
    if (*p == '[') {
        return container(J_ARR, ']');
    }
    if (*p == '"') {
        n = new_node(J_STR);
        if (n < 0 || string(&json_nodes[n].str, &json_nodes[n].str_len) != 0) {
            return -1;
        }
        return n;
    }
    if (strncmp(p, "true", 4) == 0 || strncmp(p, "false", 5) == 0) {
        n = new_node(J_BOOL);
        if (n >= 0) {
            json_nodes[n].num = *p == 't';
        }
        p += *p == 't' ? 4 : 5;
        return n;
    }
    if (strncmp(p, "null", 4) == 0) {
        p += 4;
        return new_node(J_NULL);
    }
    {
        char *end;
        double v = strtod(p, &end);
        if (end == p) {
            return -1;
        }
        p = end;
        n = new_node(J_NUM);
        if (n >= 0) {
            json_nodes[n].num = v;
        }
        return n;
    }
}

int json_parse(const char *text)
{
    used = 0;
    p = text;
    return value();
}

int json_get(int obj, const char *key)
{
    int c;
    int len = (int)strlen(key);
    if (obj < 0) {
        return -1;
    }
    for (c = json_nodes[obj].first; c >= 0; c = json_nodes[c].next) {
        if (json_nodes[c].key_len == len && strncmp(json_nodes[c].key, key, (size_t)len) == 0) {
            return c;
        }
    }
    return -1;
}

int json_is(int node, const char *s)
{
    int len = (int)strlen(s);
    return node >= 0 && json_nodes[node].type == J_STR && json_nodes[node].str_len == len &&
           strncmp(json_nodes[node].str, s, (size_t)len) == 0;
}

int json_copy(int node, char *buf, int size)
{
    int len;
    if (node < 0 || json_nodes[node].type != J_STR || json_nodes[node].str_len >= size) {
        return -1;
    }
    len = json_nodes[node].str_len;
    memcpy(buf, json_nodes[node].str, (size_t)len);
    buf[len] = '\0';
    return len;
}
