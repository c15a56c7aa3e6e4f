#!/usr/bin/env python3
"""XGBoost on the split `seaway fuel compare --export-split` wrote: fit time, R², one-row latency.

Usage: fuel_xgboost.py SPLIT_DIR TREES DEPTH LEARNING_RATE BINS THREADS
"""
import json
import sys
import time

import numpy as np
import pandas as pd
import xgboost as xgb


def load(path):
    df = pd.read_csv(path)
    y = df.pop("fcr_mt_per_h").to_numpy(dtype=np.float32)
    return df.to_numpy(dtype=np.float32), y


def main(split, trees, depth, lr, bins, threads):
    xtr, ytr = load(f"{split}/train.csv")
    xte, yte = load(f"{split}/test.csv")
    params = {
        "tree_method": "hist", "max_depth": depth, "eta": lr, "max_bin": bins, "lambda": 1.0,
        "nthread": threads, "seed": 0, "objective": "reg:squarederror",
    }
    t0 = time.perf_counter()
    dtrain = xgb.DMatrix(xtr, label=ytr)
    booster = xgb.train(params, dtrain, num_boost_round=trees)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    pred = booster.inplace_predict(xte)
    predict_s = time.perf_counter() - t0
    r2 = 1.0 - float(np.sum((pred - yte) ** 2) / np.sum((yte - yte.mean()) ** 2))
    n = 2000
    t0 = time.perf_counter()
    for i in range(n):
        j = i % len(xte)
        booster.inplace_predict(xte[j:j + 1])
    one_us = (time.perf_counter() - t0) / n * 1e6
    booster.save_model(f"{split}/xgboost_model.json")
    print(json.dumps({
        "xgboost": xgb.__version__, "rows_train": len(ytr), "rows_test": len(yte), "fit_s": fit_s,
        "predict_s": predict_s, "r2": r2, "predict_one_us": one_us, "threads": threads,
    }))


if __name__ == "__main__":
    a = sys.argv[1:]
    main(a[0], int(a[1]), int(a[2]), float(a[3]), int(a[4]), int(a[5]))
