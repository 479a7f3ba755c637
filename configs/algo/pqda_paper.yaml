# @package _global_
# PQDA as the paper writes it: `pqda` with a background b_t per stacked frame o_t (section "Foreground-Background
# Decoupled Augmentation"), eq. 5's buffer action on the clean side and PAQC averaged over the Q heads. `pqda` keeps
# one background for the whole stack: the diagnostic study (results/diagnostic/README.md) found it no worse on
# video_hard and better on the training look (README "Why pqda's defaults").
defaults:
  - pqda
  - _self_
preset: pqda_paper
augment:
  motion: per_frame
