#!/usr/bin/env python3
"""XGBoost (depth-wise) and LightGBM (leaf-wise) on the split `seaway fuel compare --export-split`
wrote, with seaway's defaults for everything the two share: test R², MAE, RMSE, rounds, fit time.

Usage: fuel_boosters.py SPLIT_DIR TREES DEPTH LEAVES LEARNING_RATE BINS EARLY_STOPPING THREADS

Both get the validation split for early stopping, L2 λ = 1, minimum hessian 1 in a leaf and no
row or column sampling, as `seaway fuel compare --no-tune` does; LightGBM's own minimum of 20
rows in a leaf is set to 1 so that only the growth policy differs.
"""
import json
import sys
import time

import lightgbm as lgb
import numpy as np
import pandas as pd
import xgboost as xgb


def load(path):
    df = pd.read_csv(path)
    y = df.pop("fcr_mt_per_h").to_numpy(dtype=np.float64)
    return df.to_numpy(dtype=np.float32), y


def scores(pred, y):
    err = pred - y
    return {
        "r2": 1.0 - float(np.sum(err**2) / np.sum((y - y.mean()) ** 2)),
        "mae": float(np.mean(np.abs(err))),
        "rmse": float(np.sqrt(np.mean(err**2))),
    }


def main(split, trees, depth, leaves, lr, bins, early, threads):
    xtr, ytr = load(f"{split}/train.csv")
    xva, yva = load(f"{split}/valid.csv")
    xte, yte = load(f"{split}/test.csv")
    out = {"rows_train": len(ytr), "rows_valid": len(yva), "rows_test": len(yte), "threads": threads}

    t0 = time.perf_counter()
    dtr = xgb.DMatrix(xtr, label=ytr)
    dva = xgb.DMatrix(xva, label=yva)
    booster = xgb.train(
        {"tree_method": "hist", "max_depth": depth, "eta": lr, "max_bin": bins, "lambda": 1.0,
         "min_child_weight": 1.0, "nthread": threads, "seed": 0, "objective": "reg:squarederror"},
        dtr, num_boost_round=trees, evals=[(dva, "valid")],
        early_stopping_rounds=early or None, verbose_eval=False)
    fit_s = time.perf_counter() - t0
    rounds = booster.best_iteration + 1 if early else trees
    pred = booster.predict(xgb.DMatrix(xte), iteration_range=(0, rounds))
    out["xgboost"] = {"version": xgb.__version__, "depth": depth, "rounds": rounds,
                      "fit_s": fit_s, **scores(pred, yte)}

    t0 = time.perf_counter()
    params = {"objective": "regression", "num_leaves": leaves, "max_depth": -1,
              "learning_rate": lr, "max_bin": bins, "lambda_l2": 1.0,
              "min_sum_hessian_in_leaf": 1.0, "min_data_in_leaf": 1, "num_threads": threads,
              "seed": 0, "verbosity": -1, "deterministic": True}
    dtr = lgb.Dataset(xtr, label=ytr, params={"max_bin": bins})
    dva = lgb.Dataset(xva, label=yva, reference=dtr)
    callbacks = [lgb.early_stopping(early, verbose=False)] if early else []
    model = lgb.train(params, dtr, num_boost_round=trees, valid_sets=[dva], callbacks=callbacks)
    fit_s = time.perf_counter() - t0
    rounds = model.best_iteration if early and model.best_iteration > 0 else trees
    pred = model.predict(xte, num_iteration=rounds)
    out["lightgbm"] = {"version": lgb.__version__, "leaves": leaves, "rounds": rounds,
                       "fit_s": fit_s, **scores(pred, yte)}
    print(json.dumps(out))


if __name__ == "__main__":
    a = sys.argv[1:]
    main(a[0], int(a[1]), int(a[2]), int(a[3]), float(a[4]), int(a[5]), int(a[6]), int(a[7]))
