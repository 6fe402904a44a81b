/* Compare a run summary with an expected file, key by key, with tolerances.

   usage: erm_jsoncompare expected.json actual.json

   The expected file is {"rtol": r, "atol": a, "expect": {...}}. Every key under "expect" must be
   in the actual summary (keys absent from "expect" are not compared). Numbers compare with
   |x - y| <= atol + rtol |y|; a number may be written {"value": y, "rtol": r, "atol": a} to set
   its own tolerance. Strings and booleans compare exactly; arrays element by element, and their
   lengths must agree. Every mismatch is printed; the exit code is the number of mismatches. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *ReadFile(const char *path)
{
  FILE *fp = fopen(path, "rb");
  long  n;
  char *buf;

  if (!fp) return NULL;
  fseek(fp, 0, SEEK_END);
  n = ftell(fp);
  fseek(fp, 0, SEEK_SET);
  buf = malloc(n + 1);
  if (buf && fread(buf, 1, n, fp) != (size_t)n) {
    free(buf);
    buf = NULL;
  }
  if (buf) buf[n] = 0;
  fclose(fp);
  return buf;
}

static int Compare(const char *path, const cJSON *exp, const cJSON *act, double rtol, double atol, int *nchecked)
{
  int bad = 0;

  if (cJSON_IsObject(exp) && cJSON_GetObjectItemCaseSensitive(exp, "value")) {
    const cJSON *r = cJSON_GetObjectItemCaseSensitive(exp, "rtol"), *a = cJSON_GetObjectItemCaseSensitive(exp, "atol");
    if (r) rtol = r->valuedouble;
    if (a) atol = a->valuedouble;
    exp = cJSON_GetObjectItemCaseSensitive(exp, "value");
  }
  if (!act) {
    printf("MISSING %s\n", path);
    return 1;
  }
  if (cJSON_IsNumber(exp)) {
    double y = exp->valuedouble, x;
    if (!cJSON_IsNumber(act)) {
      printf("TYPE    %s: expected a number\n", path);
      return 1;
    }
    x = act->valuedouble;
    (*nchecked)++;
    if (!(fabs(x - y) <= atol + rtol * fabs(y))) {
      printf("DIFFER  %s: got %.12g, expected %.12g (|diff| %.3g > atol %.3g + rtol %.3g * |expected|)\n", path, x, y, fabs(x - y), atol, rtol);
      return 1;
    }
    printf("ok      %s = %.12g (expected %.12g, |diff| %.3g)\n", path, x, y, fabs(x - y));
    return 0;
  }
  if (cJSON_IsString(exp)) {
    (*nchecked)++;
    if (!cJSON_IsString(act) || strcmp(exp->valuestring, act->valuestring)) {
      printf("DIFFER  %s: got \"%s\", expected \"%s\"\n", path, cJSON_IsString(act) ? act->valuestring : "(not a string)", exp->valuestring);
      return 1;
    }
    printf("ok      %s = \"%s\"\n", path, act->valuestring);
    return 0;
  }
  if (cJSON_IsBool(exp)) {
    (*nchecked)++;
    if (!cJSON_IsBool(act) || cJSON_IsTrue(exp) != cJSON_IsTrue(act)) {
      printf("DIFFER  %s: expected %s\n", path, cJSON_IsTrue(exp) ? "true" : "false");
      return 1;
    }
    printf("ok      %s = %s\n", path, cJSON_IsTrue(act) ? "true" : "false");
    return 0;
  }
  if (cJSON_IsArray(exp)) {
    int ne = cJSON_GetArraySize(exp), na = cJSON_GetArraySize(act);
    if (!cJSON_IsArray(act) || ne != na) {
      printf("DIFFER  %s: array of %d expected, got %d\n", path, ne, cJSON_IsArray(act) ? na : -1);
      return 1;
    }
    for (int i = 0; i < ne; i++) {
      char sub[1024];
      snprintf(sub, sizeof(sub), "%s[%d]", path, i);
      bad += Compare(sub, cJSON_GetArrayItem(exp, i), cJSON_GetArrayItem(act, i), rtol, atol, nchecked);
    }
    return bad;
  }
  if (cJSON_IsObject(exp)) {
    const cJSON *item;
    cJSON_ArrayForEach(item, exp)
    {
      char sub[1024];
      snprintf(sub, sizeof(sub), "%s%s%s", path, *path ? "." : "", item->string);
      bad += Compare(sub, item, cJSON_GetObjectItemCaseSensitive(act, item->string), rtol, atol, nchecked);
    }
    return bad;
  }
  printf("BADSPEC %s: unsupported expected value\n", path);
  return 1;
}

int main(int argc, char **argv)
{
  char        *es, *as;
  cJSON       *e, *a;
  const cJSON *r, *t;
  int          bad, nchecked = 0;

  if (argc != 3) {
    fprintf(stderr, "usage: %s expected.json actual.json\n", argv[0]);
    return 2;
  }
  es = ReadFile(argv[1]);
  as = ReadFile(argv[2]);
  if (!es || !as) {
    fprintf(stderr, "cannot read %s\n", es ? argv[2] : argv[1]);
    return 2;
  }
  e = cJSON_Parse(es);
  a = cJSON_Parse(as);
  if (!e || !a) {
    fprintf(stderr, "invalid JSON in %s\n", e ? argv[2] : argv[1]);
    return 2;
  }
  r   = cJSON_GetObjectItemCaseSensitive(e, "rtol");
  t   = cJSON_GetObjectItemCaseSensitive(e, "atol");
  bad = Compare("", cJSON_GetObjectItemCaseSensitive(e, "expect"), a, r ? r->valuedouble : 1e-10, t ? t->valuedouble : 1e-12, &nchecked);
  if (!nchecked) {
    printf("nothing was compared: the expected file has no \"expect\" values\n");
    bad = 1;
  }
  printf("%d of %d values differ\n", bad, nchecked);
  cJSON_Delete(e);
  cJSON_Delete(a);
  free(es);
  free(as);
  return bad > 125 ? 125 : bad;
}
